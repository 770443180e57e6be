"""Primitive builders the tasks share: rigid bodies from boxes/cylinders/spheres, and
articulated objects whose links slide or hinge (drawers, switches, doors).

Nothing here loads a mesh: every shape is a primitive with a matching collision shape.
Joints are passive (no drive), as RLBench's; friction and damping make them stay put.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sapien
from mani_skill.envs.scene import ManiSkillScene
from mani_skill.utils.structs import Actor, Articulation

Color = tuple[float, float, float, float]

WOOD: Color = (0.55, 0.38, 0.22, 1.0)
METAL: Color = (0.55, 0.57, 0.6, 1.0)
DARK: Color = (0.15, 0.15, 0.17, 1.0)
RED: Color = (0.8, 0.15, 0.1, 1.0)
WHITE: Color = (0.92, 0.92, 0.9, 1.0)
"""Colours used across the tasks (rgba)."""
ORIGIN = sapien.Pose()
"""The identity pose: a body's default initial pose (one shared instance; nothing here changes it)."""


@dataclass(frozen=True)
class Shape:
    """One primitive of a body: a box (half_size), a cylinder along x (radius, half_length) or a sphere (radius)."""

    kind: str
    size: tuple[float, ...]
    pose: sapien.Pose = field(default_factory=sapien.Pose)
    color: Color = WOOD
    collision: bool = True


def box(half_size: tuple[float, float, float], p=(0.0, 0.0, 0.0), q=(1.0, 0.0, 0.0, 0.0),
        color: Color = WOOD, collision: bool = True) -> Shape:
    """A box of the given half sizes (m) at pose (p, q) in its body frame."""
    return Shape("box", tuple(half_size), sapien.Pose(p=list(p), q=list(q)), color, collision)


def cylinder(radius: float, half_length: float, p=(0.0, 0.0, 0.0), q=(1.0, 0.0, 0.0, 0.0),
             color: Color = METAL, collision: bool = True) -> Shape:
    """A cylinder along its local x axis (m) at pose (p, q) in its body frame."""
    return Shape("cylinder", (radius, half_length), sapien.Pose(p=list(p), q=list(q)), color, collision)


def sphere(radius: float, p=(0.0, 0.0, 0.0), color: Color = WHITE, collision: bool = True) -> Shape:
    """A sphere (m) centred at p in its body frame."""
    return Shape("sphere", (radius,), sapien.Pose(p=list(p)), color, collision)


def material(friction: float = 1.0, restitution: float = 0.0) -> sapien.physx.PhysxMaterial:
    """A physics material with equal static and dynamic friction."""
    return sapien.physx.PhysxMaterial(friction, friction, restitution)


def _add_shapes(builder, shapes: list[Shape], friction: float, density: float) -> None:
    """Add visual and collision geometry of each shape to an actor or link builder."""
    mat = material(friction)
    for s in shapes:
        look = sapien.render.RenderMaterial(base_color=list(s.color))
        if s.kind == "box":
            builder.add_box_visual(pose=s.pose, half_size=s.size, material=look)
            if s.collision:
                builder.add_box_collision(pose=s.pose, half_size=s.size, material=mat, density=density)
        elif s.kind == "cylinder":
            builder.add_cylinder_visual(pose=s.pose, radius=s.size[0], half_length=s.size[1], material=look)
            if s.collision:
                builder.add_cylinder_collision(pose=s.pose, radius=s.size[0], half_length=s.size[1],
                                               material=mat, density=density)
        elif s.kind == "sphere":
            builder.add_sphere_visual(pose=s.pose, radius=s.size[0], material=look)
            if s.collision:
                builder.add_sphere_collision(pose=s.pose, radius=s.size[0], material=mat, density=density)
        else:
            raise ValueError(f"unknown shape kind {s.kind!r}")


def build_body(scene: ManiSkillScene, name: str, shapes: list[Shape], body_type: str = "dynamic",
               initial_pose: sapien.Pose = ORIGIN, friction: float = 1.0,
               density: float = 500.0) -> Actor:
    """A rigid body made of primitives; body_type is 'dynamic', 'kinematic' or 'static'."""
    builder = scene.create_actor_builder()
    _add_shapes(builder, shapes, friction, density)
    builder.initial_pose = initial_pose
    build = {"dynamic": builder.build, "kinematic": builder.build_kinematic, "static": builder.build_static}
    if body_type not in build:
        raise ValueError(f"body_type must be one of {sorted(build)}, got {body_type!r}")
    return build[body_type](name=name)


@dataclass(frozen=True)
class Link:
    """A moving link of an articulated object, attached to the root by one passive joint."""

    name: str
    shapes: list[Shape]
    joint_type: str
    """'prismatic' (slides along the joint frame's x axis) or 'revolute' (turns about it)."""
    joint_pose: sapien.Pose
    """The joint frame in the root's frame; the link's frame coincides with it at q = 0."""
    limits: tuple[float, float]
    """Joint range (m or rad)."""
    friction: float = 0.05
    damping: float = 1.0


def build_articulated(scene: ManiSkillScene, name: str, root_shapes: list[Shape], links: list[Link],
                      initial_pose: sapien.Pose = ORIGIN, friction: float = 1.0,
                      density: float = 500.0) -> Articulation:
    """A fixed-root articulated object: a root body plus links on prismatic or revolute joints."""
    builder = scene.create_articulation_builder()
    root = builder.create_link_builder()
    root.set_name(f"{name}_root")
    _add_shapes(root, root_shapes, friction, density)
    for link in links:
        if link.joint_type not in ("prismatic", "revolute"):
            raise ValueError(f"joint_type must be 'prismatic' or 'revolute', got {link.joint_type!r}")
        child = builder.create_link_builder(root)
        child.set_name(link.name)
        child.set_joint_name(f"{link.name}_joint")
        child.set_joint_properties(link.joint_type, limits=[list(link.limits)], pose_in_parent=link.joint_pose,
                                   pose_in_child=sapien.Pose(), friction=link.friction, damping=link.damping)
        _add_shapes(child, link.shapes, friction, density)
    builder.initial_pose = initial_pose
    return builder.build(name=name, fix_root_link=True)
