"""The trainer's online episodes (paper Sec. V; YARR's env runner made synchronous): `OnlineRunner` steps the N
envs of one env with a method's `Stack` (observe -> act -> auxiliary rewards) and hands over each ended episode's
replay rows as one chain."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator

import torch

from ota_skill.agents import augment, rewards
from ota_skill.agents.qattention import TASK_REWARD
from ota_skill.agents.stack import Stack
from ota_skill.sim import ActiveCameraEnv, reset_envs
from ota_skill.sim.executor import is_invalid
from ota_skill.vision.occupancy import OccupancyConfig, roi_entropy

SUCCESS_WINDOW = 10
"""Episodes in the running training success rate."""


def _env_rows(rows: dict[str, torch.Tensor], i: int) -> dict[str, torch.Tensor]:
    """Env i's part (1, ...) of batched replay fields."""
    return {k: v[i:i + 1] for k, v in rows.items()}


class OnlineRunner:
    """Steps the N envs of one env (`num_envs`) with the stack: observe (active) -> act -> auxiliary rewards ->
    replay rows, per env.

    The next-state fields of step t are step t + 1's inputs; the last step of an episode takes them from
    `Stack.preview` of the final observation (the camera stays where it is). An episode's rows are handed
    over when it ends, as one chain (so that n-step returns can be formed along it); its env takes the next
    training seed at the next step, with ManiSkill's partial reset when N > 1 (the others go on).
    """

    def __init__(self, env, stack: Stack, seeds: Iterator[int], deterministic: bool = True):
        self.env, self.stack, self.seeds, self.deterministic = env, stack, seeds, deterministic
        cfg = stack.config
        self.occupancy = OccupancyConfig(stride=cfg.occupancy_stride, samples=cfg.occupancy_samples)
        self.n = env.unwrapped.num_envs
        self.obs, self.pending, self.steps = None, [None] * self.n, [0] * self.n
        self.rows: list[list] = [[] for _ in range(self.n)]
        self.to_reset, self.env_seeds = list(range(self.n)), [0] * self.n
        self.started, self.episodes, self.successes = 0, 0, deque(maxlen=SUCCESS_WINDOW)
        self.episode_logs: list[dict] = []
        """One row per episode ended since the trainer last read them (success, length, execution failure)."""

    def _reset(self) -> None:
        """Start the next training episode in every env of `to_reset` (all of them at first)."""
        for i in self.to_reset:
            self.env_seeds[i] = next(self.seeds)
            self.pending[i], self.steps[i], self.rows[i] = None, 0, []
        self.obs, _ = reset_envs(self.env, self.env_seeds, self.to_reset)
        self.stack.reset()
        self.started += len(self.to_reset)
        self.to_reset = []

    def step(self) -> list[tuple[dict, torch.Tensor, torch.Tensor]]:
        """One act step of every env (after its observe step); the rows (T, ...), terminal and timeout of each
        episode that ended with it."""
        stack = self.stack
        if self.to_reset:
            self._reset()
        obs_t = self.obs
        obs_v = obs_t
        if stack.active:
            view = stack.act(obs_t, self.deterministic).action
            obs_v, *_ = self.env.step({"view": view})
        pose = stack.act(obs_v, self.deterministic).action
        rows, roi = dict(stack.step_rows), stack.roi
        for i in range(self.n):
            if self.pending[i] is not None:
                self.rows[i].append(self._finish(self.pending[i], _env_rows(rows, i)))
        obs_n, _, terminated, truncated, info = self.env.step({"pose": pose})
        self.steps = [t + 1 for t in self.steps]
        truncated = truncated.cpu() | (torch.tensor(self.steps) >= ActiveCameraEnv.MAX_STEPS)
        nbv_aux, nbp_aux = self.aux_rewards(obs_t, obs_v, obs_n, roi, info)
        success, terminated = info["success"].float().cpu(), terminated.cpu()
        pending = ({**{k: v.cpu() for k, v in rows.items()}, TASK_REWARD.name: augment.TERMINAL_REWARD * success,
                    **stack.nbv.layer_config.keys.row(aux_reward=nbv_aux.cpu(), demo_weight=torch.zeros_like(success)),
                    **stack.nbp.layer_config.keys.row(aux_reward=nbp_aux.cpu(), demo_weight=torch.zeros_like(success))})
        timeout = truncated & ~terminated
        self.pending = [(_env_rows(pending, i), terminated[i:i + 1], timeout[i:i + 1]) for i in range(self.n)]
        self.obs = obs_n
        ended = [i for i in range(self.n) if bool(terminated[i] | truncated[i])]
        if not ended:
            return []
        preview = stack.preview(obs_n)
        episodes = []
        for i in ended:
            self.rows[i].append(self._finish(self.pending[i], None, _env_rows(preview, i)))
            self.episodes += 1
            self.successes.append(float(success[i]))
            self.episode_logs.append({"train/episode_success": float(success[i]), "train/episode_length": self.steps[i],
                                      "train/execution_failure": float(info["fail"][i])})
            chain = self.rows[i]
            episodes.append(({k: torch.cat([r[k] for r, _, _ in chain]) for k in chain[0][0]},
                             torch.cat([t for _, t, _ in chain]), torch.cat([o for _, _, o in chain])))
        self.to_reset = ended
        return episodes

    def _finish(self, pending, next_rows: dict | None, preview: dict | None = None):
        """A pending row with its next-state fields from the next step's rows (or a preview)."""
        row, terminal, timeout = pending
        row = dict(row)
        for layer in (self.stack.nbv, self.stack.nbp):
            k = layer.layer_config.keys
            for key, now in ((k.next_voxels, k.voxels), (k.next_proprio, k.proprio)):
                row[key] = (next_rows[now] if next_rows is not None else preview[key]).cpu()
        return row, terminal, timeout

    def aux_rewards(self, obs_t, obs_v, obs_n, roi, info) -> tuple[torch.Tensor, torch.Tensor]:
        """(r_e + r_i, r_i) of one step; zeros without auxiliary rewards."""
        stack, cfg = self.stack, self.stack.config
        zeros = torch.zeros(roi.shape[0])
        if not cfg.aux_rewards:
            return zeros, zeros
        bounds = stack.nbv.bounds(1)[0].cpu()
        roi = roi.cpu()
        after = augment.obs_logodds(obs_v, stack.cameras, bounds, self.occupancy).cpu()
        nonempty = rewards.roi_nonempty(after, bounds, roi, cfg.roi_size, cfg.occupied_probability)
        executed = ~is_invalid(info["execution_status"].cpu())
        r_i = rewards.interaction_reward(executed, obs_n["extra"]["tcp_pose"][:, :3].cpu().float(), roi, nonempty,
                                         cfg.reach_reward, cfg.reach_radius)
        r_e = zeros
        if cfg.choose_view:
            before = augment.obs_logodds(obs_t, stack.cameras, bounds, self.occupancy).cpu()
            r_e = rewards.entropy_reward(roi_entropy(before, bounds, roi, cfg.roi_size),
                                         roi_entropy(after, bounds, roi, cfg.roi_size), cfg.entropy_k)
        return r_e + r_i, r_i
