"""The two-layer Q-attention stack every method runs (paper Sec. IV-A; the released `QAttentionStackAgent`).

Depth 0 (`nbv`) sees the 1 m scene grid and picks an ROI voxel; with `choose_view` it is the NBV layer
and also picks the next viewpoint (observe phase), otherwise it is C2FARM's coarse depth (`ROIAgent`).
Depth 1 (`nbp`) sees the 0.3 m crop around that ROI and picks the gripper pose (act phase). The agent
reads raw ManiSkill observations (`sensor_data`, `sensor_param`, `extra`) of its cameras, fuses them
into one world point cloud and builds the 12-d proprio vector. `act` answers the phase the env is in
(`obs["extra"]["phase"]`): a viewpoint (N, 2) in observe, a pose (N, 8) in act; the replay fields of
the current step accumulate in `step_rows`. `update` is the double-DQN update of both layers (`td`)
or the cross-entropy of their Q-maps and heads against the demo actions (`bc`, `losses.cross_entropy`).
`TrainedPolicy` is the evaluation-facing face (it implements `ota_skill.evaluation.evaluator.Policy`): `reset`,
`observe(obs) -> view`, `act(obs) -> pose`, `roi`; `load_policy(run_dir)` builds it from a training run's config and
checkpoint, without the trainer.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

from ota_skill.agents import losses
from ota_skill.agents.base import ActResult, Agent
from ota_skill.agents.checkpoint import CHECKPOINT, kept_checkpoint, read_checkpoint
from ota_skill.agents.discretise import normalise_viewpoint
from ota_skill.agents.methods import MethodConfig
from ota_skill.agents.nbp import NBPAgent, NBPConfig
from ota_skill.agents.nbv import NBVAgent, NBVConfig
from ota_skill.agents.qattention import TASK_REWARD, LayerAgent, QAttentionConfig, aligned_inputs
from ota_skill.agents.returns import RETURN_STEPS, n_step_rows
from ota_skill.agents.scene import ROIAgent, SceneAgent
from ota_skill.agents.schedule import lr_factor
from ota_skill.sim.active_env import ActiveCameraEnv, Phase
from ota_skill.sim.viewpoints import GRIDS
from ota_skill.utils.files import atomic_path
from ota_skill.vision.pointcloud import obs_point_cloud

SCENE_BOUNDS = ActiveCameraEnv.SCENE_BOUNDS
"""The 1 m^3 scene grid of depth 0, relative to the viewpoint centre (m)."""
CPU_MEMORY_FORMAT = torch.channels_last_3d
"""Conv weight layout on CPU: channels-last makes a width-16 update about a quarter faster (same values)."""
WORKSPACE_MARGIN = 1e-3
"""Pose targets are clamped this far inside the env's workspace (m), as a crop may reach past it."""


def proprio_of(extra: Mapping[str, torch.Tensor], grid) -> torch.Tensor:
    """The 12-d proprio vector (N, 12): gripper_open, finger joints (2), tcp xyz, tcp wxyz, normalised view (2)."""
    tcp = extra["tcp_pose"].float()
    return torch.cat([extra["gripper_open"].float().reshape(-1, 1), extra["finger_qpos"].float(), tcp[:, :3],
                      tcp[:, 3:7], normalise_viewpoint(extra["camera"].float(), grid)], dim=-1)


class Stack(Agent):
    """Depth 0 (NBV or ROI) then depth 1 (NBP) over the same raw observations; one method's agent."""

    def __init__(self, config: MethodConfig):
        self.config = config
        self.cameras, self.active = config.cameras, config.active
        self.grid = GRIDS[config.viewpoint_grid]
        base = QAttentionConfig(width=config.width, latent=config.latent, dense_feats=config.dense_feats,
                                weight_decay=config.weight_decay, grad_clip=config.grad_clip, tau=config.tau,
                                gamma=config.gamma, l1_lambda=config.l1_lambda, reward_scale=config.reward_scale,
                                margin=config.margin, ce_lambda=config.ce_lambda, explore_std=config.explore_std,
                                proprio_quaternion=config.proprio_quaternion, voxel_head=config.voxel_head)
        nbv_layer = replace(base, lr=config.nbv_lr, margin_lambda=config.nbv_margin_lambda)
        nbp_layer = replace(base, lr=config.nbp_lr, margin_lambda=config.nbp_margin_lambda)
        align = config.align and self.active
        self.nbv: SceneAgent
        if config.choose_view:
            self.nbv = NBVAgent(NBVConfig(scene_bounds=SCENE_BOUNDS, grid=config.viewpoint_grid, align=align,
                                          layer=nbv_layer))
        else:
            self.nbv = ROIAgent(SCENE_BOUNDS, self.grid.centre, nbv_layer)
        self.nbp = NBPAgent(NBPConfig(align=align, centre=self.grid.centre, layer=nbp_layer))
        self.roi: torch.Tensor | None = None
        self.step_rows: dict[str, torch.Tensor] = {}
        self.priorities: torch.Tensor | None = None

    # -- the Agent interface ----------------------------------------------------------------------
    def build(self, training: bool, device: torch.device | str = "cpu") -> None:
        """Build both layers on `device` (with targets and optimisers when training)."""
        self.nbv.build(training, device)
        self.nbp.build(training, device)
        self.device = self.nbp.layer.device
        if self.device.type == "cpu":
            for agent in (self.nbv, self.nbp):
                for net in (agent.layer.online, getattr(agent.layer, "target", None)):
                    if net is not None:
                        net.to(memory_format=CPU_MEMORY_FORMAT)

    def reset(self) -> None:
        """Forget the ROI and the rows of the step in progress."""
        self.roi, self.step_rows = None, {}

    def act(self, obs: Mapping, deterministic: bool = True) -> ActResult:
        """The action for the env's phase: NBV viewpoint (N, 2) in observe, NBP pose (N, 8) in act."""
        inp = self.inputs(obs)
        if int(obs["extra"]["phase"].reshape(-1)[0]) == Phase.OBSERVE:
            if not self.active:
                raise RuntimeError(f"{self.config.name} has no active camera; the env should never observe")
            res = self.nbv.act(inp, deterministic)
            self.roi, self.step_rows = res.info["roi"], dict(res.replay_elements)
            return res
        if not self.active:
            res = self.nbv.act(inp, deterministic)
            self.roi, self.step_rows = res.info["roi"], dict(res.replay_elements)
        if self.roi is None:
            raise RuntimeError("act before observe: the NBP layer needs the NBV's ROI of this step")
        res = self.nbp.act({**inp, "roi": self.roi}, deterministic)
        self.step_rows.update(res.replay_elements)
        return ActResult(self.clamp_pose(res.action), res.replay_elements, {"roi": self.roi})

    def update(self, step: int, batch: Mapping[str, torch.Tensor]) -> dict[str, float]:
        """One update of both layers (`td` or `bc`) at the schedule's learning rate for update `step`
        (`schedule.lr_factor`); the summed TD priorities land in `priorities`."""
        layers = [a for a in (self.nbv, self.nbp) if a.layer_config.lr > 0]
        factor = lr_factor(self.config.lr_schedule, step, self.config.updates, self.config.lr_warmup)
        for a in layers:
            a.layer.scale_lr(factor)
        if self.config.loss == "bc":
            self.priorities = None
            return {k: v for a in layers for k, v in self.bc_update(a, batch).items()}
        logs = {k: v for a in layers for k, v in a.update(step, batch).items()}
        self.priorities = sum(a.priorities for a in layers) if layers else None
        return logs

    def save(self, path: str | Path) -> None:
        """Write both layers (online, target, Adam) to one safetensors file, atomically."""
        with atomic_path(path) as tmp:
            save_file({k: v.detach().contiguous().cpu() for k, v in self.state_dict().items()}, str(tmp))

    def load(self, path: str | Path) -> None:
        """Read a file written by `save` (or a trainer checkpoint) onto this stack's device."""
        self.load_state_dict(load_file(str(path)))

    # -- preprocessing ------------------------------------------------------------------------------
    def inputs(self, obs: Mapping) -> dict[str, torch.Tensor]:
        """Raw obs -> fused world points (N, P, 3), rgb, valid, proprio (N, 12) and camera view (N, 2)."""
        points, rgb, valid = obs_point_cloud(obs, self.cameras)
        extra = obs["extra"]
        return {"points": points, "rgb": rgb, "valid": valid, "proprio": proprio_of(extra, self.grid),
                "view": extra["camera"].float()}

    def nbp_inputs(self, inp: Mapping[str, torch.Tensor], roi: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Depth-1 voxels (crop around world roi (N, 3)) and aligned proprio of preprocessed inputs."""
        dev = self.nbp.layer.device
        centre, phi = self.nbp.frame(inp["view"])
        return aligned_inputs(inp["points"].to(dev), inp["rgb"].to(dev), inp["valid"].to(dev),
                              inp["proprio"].to(dev, torch.float32), self.nbp.bounds(roi, inp["view"]), centre, phi,
                              self.nbp.layer_config.voxel_size, self.nbp.layer_config.proprio_quaternion)

    def encode_roi(self, roi: torch.Tensor, goal: torch.Tensor, view: torch.Tensor):
        """Depth-0 label: world ROI (N, 3), goal view (N, 2) from view (N, 2) -> (index, bins, ROI voxel centre)."""
        index, bins = self.nbv.encode(roi, goal, view)
        return index, bins, self.nbv.decode(index, bins, view)[0]

    def preview(self, obs: Mapping) -> dict[str, torch.Tensor]:
        """Next-state fields of an episode's last observation, greedy, without moving the camera."""
        inp = self.inputs(obs)
        res = self.nbv.act(inp, True)
        voxels, proprio = self.nbp_inputs(inp, res.info["roi"])
        n = self.nbv.layer_config.keys
        return {**n.row(next_voxels=res.replay_elements[n.voxels], next_proprio=res.replay_elements[n.proprio]),
                **self.nbp.layer_config.keys.row(next_voxels=voxels.half(), next_proprio=proprio)}

    def clamp_pose(self, action: torch.Tensor) -> torch.Tensor:
        """Pose actions (N, 8) with the position clamped inside the env's workspace."""
        c = torch.tensor(self.grid.centre, device=action.device).repeat(2)
        b = torch.tensor(SCENE_BOUNDS, device=action.device) + c
        out = action.clone()
        out[:, :3] = torch.maximum(torch.minimum(action[:, :3], b[3:] - WORKSPACE_MARGIN), b[:3] + WORKSPACE_MARGIN)
        return out

    # -- learning -----------------------------------------------------------------------------------
    def replay_elements(self):
        """Declared replay fields of both layers plus the shared task reward and return length."""
        return [*self.nbv.layer.replay_elements(), *self.nbp.layer.replay_elements(), TASK_REWARD, RETURN_STEPS]

    def n_step_rows(self, rows: Mapping[str, torch.Tensor], terminal: torch.Tensor, timeout: torch.Tensor):
        """Rows of whole chains (a demo's, or one online episode) with the method's `n_step` returns."""
        layers = (self.nbv.layer_config.keys, self.nbp.layer_config.keys)
        rewards = [TASK_REWARD.name, *(k.aux_reward for k in layers)]
        nexts = [key for k in layers for key in (k.next_voxels, k.next_proprio)]
        return n_step_rows(rows, terminal, timeout, self.config.n_step, self.config.gamma, rewards, nexts)

    @staticmethod
    def bc_update(agent: LayerAgent, batch: Mapping[str, torch.Tensor]) -> dict[str, float]:
        """One cross-entropy step of a layer on its demo labels."""
        layer, n, k = agent.layer, agent.layer_config.name, agent.layer_config.keys
        dev = layer.device
        index = batch[k.voxel_index].to(dev)
        q_map, head_q = layer.online(batch[k.voxels].to(dev, torch.float32), batch[k.proprio].to(dev), index)
        ce = losses.cross_entropy(q_map, head_q, index, batch[k.head_bins].to(dev), agent.layer_config.head_bins)
        loss = (ce * batch[k.demo_weight].to(dev)).mean()
        layer.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_value_(layer.online.parameters(), agent.layer_config.grad_clip)
        layer.optimizer.step()
        return {f"losses/{n}/bc": float(loss.detach())}

    def state_dict(self) -> dict[str, torch.Tensor]:
        """Flat tensors of both layers, prefixed `nbv.` and `nbp.`."""
        return {f"{a.layer_config.name}.{k}": v for a in (self.nbv, self.nbp) for k, v in a.layer.state_dict().items()}

    def load_state_dict(self, state: Mapping[str, torch.Tensor]) -> None:
        """Restore `state_dict` output (only `online.*` is read when not training)."""
        for a in (self.nbv, self.nbp):
            p = a.layer_config.name + "."
            a.layer.load_state_dict({k[len(p):]: v for k, v in state.items() if k.startswith(p)})


class TrainedPolicy:
    """A trained method as the evaluation protocol drives it (greedy, no learning)."""

    def __init__(self, stack: Stack, meta: Mapping | None = None):
        self.stack = stack
        self.meta = dict(meta or {})
        """What the run recorded: task, method, seed, profile."""
        self.camera_set = stack.config.camera_set
        """The env's `camera_set` this policy needs."""
        self.observes = stack.active
        """Whether `observe` is called before every `act` (active camera)."""

    @property
    def roi(self) -> torch.Tensor | None:
        """World ROI centre (N, 3) of the last step (None before the first)."""
        return self.stack.roi

    def reset(self) -> None:
        """Call at every env reset."""
        self.stack.reset()

    @torch.no_grad()
    def observe(self, obs: Mapping) -> torch.Tensor:
        """Next viewpoint (N, 2) (theta, phi) rad, world frame, for the env's observe phase."""
        if not self.observes:
            raise RuntimeError(f"{self.stack.config.name} uses fixed cameras: it has no observe phase")
        self._expect(obs, Phase.OBSERVE)
        return self.stack.act(obs).action

    @torch.no_grad()
    def act(self, obs: Mapping) -> torch.Tensor:
        """Gripper target (N, 8) [xyz, wxyz, gripper_open], world frame, for the env's act phase."""
        self._expect(obs, Phase.ACT)
        return self.stack.act(obs).action

    @staticmethod
    def _expect(obs: Mapping, phase: Phase) -> None:
        """Raise unless the observation comes from the env in `phase`."""
        got = int(obs["extra"]["phase"].reshape(-1)[0])
        if got != phase:
            raise RuntimeError(f"the observation is from the {Phase(got).name.lower()} phase, "
                               f"this call needs the {phase.name.lower()} phase")


def default_device() -> str:
    """CUDA when available, else CPU."""
    return "cuda" if torch.cuda.is_available() else "cpu"


def load_policy(run_dir: str | Path, device: str | None = None, updates: int | None = None) -> TrainedPolicy:
    """The greedy `TrainedPolicy` of a trained run (its last checkpoint, or the one it kept at `updates`), for the
    evaluation protocol."""
    run_dir = Path(run_dir)
    resolved = json.loads((run_dir / "config.json").read_text())
    stack = Stack(MethodConfig.from_dict(resolved["config"]))
    stack.build(training=False, device=device or default_device())
    tensors, meta = read_checkpoint(run_dir, CHECKPOINT if updates is None else kept_checkpoint(updates))
    stack.load_state_dict({k: v for k, v in tensors.items() if ".online." in k})
    return TrainedPolicy(stack, {k: resolved[k] for k in ("task", "method", "seed", "profile")}
                  | {"updates": meta["updates"], "finished": bool(meta.get("finished"))})
