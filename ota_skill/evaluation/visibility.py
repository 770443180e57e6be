"""The target's visibility: which task object each demo waypoint acts on, and how much of it a view shows.

At an act step the *target* is the task object of the next demo waypoint the episode has not
reached (`DemoProgress`). The demo's waypoints are the task's `demo_keyframes`, taken once after reset as the demo
recorder takes them; each is assigned the task object nearest its tool position (the distance to the nearest of the
object's collision shapes, each as its oriented bounding box; inside several, the smallest box wins, so a handle
wins over the drawer front it sits on). A waypoint counts as reached once an act step ends with the tool within
`REACHED` of it; then the next one is the target (the last one stays the target).

The target's visibility in a camera (`visible_share`) is the number of its segmentation pixels in
the view the policy acted on over the number it has when every other body is hidden (one more
render of that camera, visibility restored before the env steps again, so no observation the
policy gets changes): 1 = in view and unoccluded, 0 = occluded or outside the frame. With several
cameras (the fixed sets) it is the best camera's share. Only on the CPU simulation: the GPU
backend cannot hide bodies between renders.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sapien
import torch
from mani_skill.utils.geometry.trimesh_utils import get_component_meshes
from mani_skill.utils.structs.link import Link

from ota_skill.sim import ActiveCameraEnv

REACHED = 0.05
"""A demo waypoint is reached when an act step ends with the tool this close to it (m): under one
of NBV's 6.25 cm scene voxels, five times the executor's 1 cm tolerance."""
DESTINATION_RADIUS = 0.15
"""Farthest an object may lie from a release point (m) to count as where the held object is taken."""
SCENE_BODIES = ("table-workspace", "ground", "camera_mount")
"""Actors of every scene that are never a target (the robot's links are not either)."""


@dataclass(frozen=True)
class Target:
    """A task object as the segmentation sees it: its name and its per-scene segmentation id."""

    name: str
    seg_id: int


Box = tuple[np.ndarray, np.ndarray]
"""A collision shape's oriented bounding box: (world -> box 4x4 transform, half extents (3,)) in metres."""
_SHAPE_BOXES: dict[int, tuple[object, list[tuple[np.ndarray, np.ndarray]]]] = {}
"""Per physx component (by id, with the component to tell a reused id): its collision shapes' boxes in its own
frame, (box -> component 4x4 transform, half extents). An oriented box costs milliseconds of trimesh, about
0.7 s for a scene's objects, and a component's shapes do not change, so each is computed once per process."""


def _shape_boxes(component) -> list[tuple[np.ndarray, np.ndarray]]:
    """A component's collision shapes' oriented boxes in its frame (`_SHAPE_BOXES`)."""
    held = _SHAPE_BOXES.get(id(component))
    if held is None or held[0] is not component:
        boxes = [(mesh.bounding_box_oriented.primitive.transform,
                  np.asarray(mesh.bounding_box_oriented.primitive.extents) / 2)
                 for mesh in get_component_meshes(component)]
        held = _SHAPE_BOXES[id(component)] = (component, boxes)
    return held[1]


def task_objects(base: ActiveCameraEnv, env_index: int = 0) -> dict[Target, list[Box]]:
    """Every task object (not the robot, table, ground or camera mount) -> its collision shapes' boxes in env
    `env_index`'s scene."""
    out = {}
    for seg_id, obj in base.segmentation_id_map.items():
        if isinstance(obj, Link):
            if obj.articulation is base.agent.robot:
                continue
            component = obj._objs[env_index]
        else:
            if obj.name in SCENE_BODIES:
                continue
            component = obj._objs[env_index].find_component_by_type(sapien.physx.PhysxRigidBaseComponent)
        world = obj.pose[env_index].sp.to_transformation_matrix()
        boxes = [(np.linalg.inv(world @ transform), half)
                 for transform, half in (_shape_boxes(component) if component is not None else ())]
        if boxes:
            out[Target(obj.name, int(seg_id))] = boxes
    return out


def _distance(point: np.ndarray, box: Box) -> tuple[float, float]:
    """(distance from a world point to an oriented box, 0 inside; the box's volume)."""
    to_box, half = box
    local = to_box[:3, :3] @ point + to_box[:3, 3]
    return float(np.linalg.norm(np.maximum(0.0, np.abs(local) - half))), float(np.prod(2 * half))


def nearest_object(point: np.ndarray, objects: dict[Target, list[Box]]) -> Target:
    """The object with the collision shape nearest `point` (3,); inside several shapes, the smallest one's."""
    if not objects:
        raise ValueError("the scene has no task object with a collision shape")
    return min(objects, key=lambda t: min(_distance(point, box) for box in objects[t]))


def demo_targets(positions: np.ndarray, opened: list[bool], objects: dict[Target, list[Box]]) -> list[Target]:
    """The task object each demo waypoint acts on, from the waypoints' tool positions (K, 3) and gripper states."""
    targets: list[Target | None] = [None] * len(positions)
    was_open, start, held, destination = True, 0, None, None
    for k, is_open in enumerate(opened):
        if was_open != is_open:
            if not is_open:  # a grasp: the approach since `start` acts on what is grasped
                held = nearest_object(positions[k], objects)
            else:  # a release: the carry since the grasp goes to where it is let go
                others = {t: b for t, b in objects.items() if t != held}
                destination = nearest_object(positions[k], others) if others else held
                if min(_distance(positions[k], b)[0] for b in objects[destination]) > DESTINATION_RADIUS:
                    destination = held
            targets[start:k + 1] = [held if not is_open else destination] * (k + 1 - start)
            start = k + 1
        was_open = is_open
    tail = held if not was_open else destination  # still holding: what is held; after a release: its destination
    return [t or tail or nearest_object(p, objects) for t, p in zip(targets, positions)]


class DemoProgress:
    """Which demo waypoint (and task object) the episode of env `env_index` goes for next; built after its reset."""

    def __init__(self, base: ActiveCameraEnv, env_index: int = 0):
        keyframes = base.demo_keyframes()
        objects = task_objects(base, env_index)
        self.names = [kf.name for kf in keyframes]
        self.positions = np.stack([kf.pose[env_index, :3].cpu().numpy() for kf in keyframes])
        self.targets = demo_targets(self.positions, [bool(kf.gripper_open[env_index] > 0.5) for kf in keyframes],
                                    objects)
        self.index = 0

    @property
    def waypoint(self) -> str:
        """The name of the waypoint the episode goes for."""
        return self.names[self.index]

    @property
    def target(self) -> Target:
        """The task object of that waypoint."""
        return self.targets[self.index]

    def update(self, tool: torch.Tensor) -> None:
        """Advance past the current waypoint if the tool position (3,) ended within `REACHED` of it."""
        near = np.linalg.norm(tool.cpu().numpy() - self.positions[self.index]) < REACHED
        if near and self.index < len(self.names) - 1:
            self.index += 1


def _pixels(segmentation: torch.Tensor, target: Target) -> int:
    """Pixels of the target in a (1, H, W, 1) segmentation image."""
    return int((segmentation == target.seg_id).sum())


def alone_pixels(base: ActiveCameraEnv, cameras: tuple[str, ...], target: Target) -> dict[str, int]:
    """Per camera, the target's pixels with every other render body hidden (visibilities restored afterwards)."""
    bodies = [(e.per_scene_id, e.find_component_by_type(sapien.render.RenderBodyComponent))
              for e in base.scene.sub_scenes[0].entities]
    bodies = [(i, b) for i, b in bodies if b is not None]
    saved = [b.visibility for _, b in bodies]
    try:
        for i, b in bodies:
            if i != target.seg_id:
                b.visibility = 0.0
        base.scene.update_render(update_sensors=True, update_human_render_cameras=False)
        out = {}
        for name in cameras:
            sensor = base.scene.sensors[name]
            sensor.capture()
            out[name] = _pixels(sensor.get_obs(rgb=False, depth=False, position=False, segmentation=True)
                                ["segmentation"], target)
        return out
    finally:
        for (_, b), v in zip(bodies, saved):
            b.visibility = v


def camera_shares(base: ActiveCameraEnv, obs: dict, target: Target, cameras: tuple[str, ...]) -> dict[str, float]:
    """Per camera, the share (0..1) of the target's pixels that `obs` (the view acted on, with segmentation) shows."""
    seen = {c: _pixels(obs["sensor_data"][c]["segmentation"], target) for c in cameras}
    alone = alone_pixels(base, cameras, target)
    # hiding bodies only uncovers pixels, so seen <= alone (tested); min() keeps a share if a renderer differed
    return {c: min(1.0, seen[c] / alone[c]) if alone[c] else 0.0 for c in cameras}


def visible_share(base: ActiveCameraEnv, obs: dict, target: Target) -> float:
    """The best share, over the env's cameras (the policy's), of the target's pixels that `obs` shows."""
    return max(camera_shares(base, obs, target, tuple(base.camera_names)).values())
