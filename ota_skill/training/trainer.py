"""The one trainer (``python -m ota_skill.train --task open_drawer --method ours --seed 0 [--profile quick]``).

Every method (`baselines/<method>.json`, `ota_skill.agents.methods`) trains here (paper Sec. V;
docs/method.md sections 2 and 7-8; YARR's `PyTorchTrainRunner` made synchronous):

1. Seed once (torch, and numpy generators derived from the seed for demo jitter, replay sampling and
   the env's training episodes).
2. Fill the prioritised replay with the method's demo transitions (`training.demo_replay`: `augment.plan_episode`
   + `augment.demo_rows`), each chain's rows with the method's `n_step` returns (`agents.returns`).
3. Alternate online env steps (NBV observe -> NBP act, auxiliary rewards, one replay row per step, an
   episode's rows added when it ends, with n-step returns along it) and updates, so that
   batch_size * updates / online transitions stays <= `replay_ratio`; no update before `warmup`
   transitions. Soft target updates happen inside every layer update.
4. Every `checkpoint_every` updates write `checkpoint.safetensors` atomically (`agents.checkpoint`: both layers
   with target nets and Adam state, the torch RNG, and in its metadata the counters and numpy RNG states).
5. Where the profile asks (`Profile.fit_heldout`), at its `eval_at` counts and the last update score how the greedy
   layers fit the training demos and held-out ones (`training.fit.fit_scores`), one ``fit/...`` metrics row each;
   this reads the weights only, so the run trains as it would without it.

A run directory holds `config.json` (`training.config.run_config`: the resolved method config, task, seed, profile),
the checkpoint, `metrics.jsonl` (`training.log`: one JSON object per log row: `update`, `episode`, `losses/...`,
`train/...`) and, with `--wandb`, a wandb run (offline unless logged in; `WANDB_MODE` wins). `--resume` continues
from the checkpoint: weights, optimiser, counters and RNG states come back; the replay is refilled from the demos
(its online part is not checkpointed: at the paper's scale it is tens of GB), and metrics rows newer than the
checkpoint are dropped. `agents.stack.load_policy(run_dir)` gives the evaluation-facing `TrainedPolicy`, without
this module.

Profiles (`training.profiles`) override the scale fields of a method config and may scale its learning
rates: `paper` (the released settings; for a CUDA GPU), `quick` (the CPU default, about 3 minutes for one
task, method and seed), `standard` (quick's settings, 4x the updates) and `smoke` (seconds of learning, for tests).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from ota_skill import tasks
from ota_skill.agents.checkpoint import CHECKPOINT, kept_checkpoint, read_checkpoint, save_checkpoint
from ota_skill.agents.methods import MethodConfig
from ota_skill.agents.online import OnlineRunner
from ota_skill.agents.replay import PrioritizedReplayBuffer
from ota_skill.agents.stack import Stack, TrainedPolicy, default_device
from ota_skill.demos.storage import DEFAULT_ROOT
from ota_skill.names import RUNS_ROOT
from ota_skill.names import run_dir as run_directory
from ota_skill.training.config import resolve, run_config
from ota_skill.training.demo_replay import demo_episodes, demo_views, fill_demos
from ota_skill.training.envs import make_env
from ota_skill.training.fit import fit_scores
from ota_skill.training.log import MetricsLog, wandb_run
from ota_skill.training.profiles import Profile, get_profile
from ota_skill.utils.files import atomic_write_text

TRAIN_SEED_OFFSET = 1_000_000
"""Training episodes of run seed s use env seeds TRAIN_SEED_OFFSET * (s + 1) + k, far from demo seeds (0, 1, ...)."""


def open_run(run_dir: Path, resolved: dict, resume: bool) -> bool:
    """Create `run_dir` and write its `config.json`; whether a checkpoint is to be restored.

    A directory that holds a run needs `resume` (FileExistsError), and resuming needs the same config (ValueError).
    """
    run_dir.mkdir(parents=True, exist_ok=True)
    has_checkpoint = (run_dir / CHECKPOINT).exists()
    if has_checkpoint and not resume:
        raise FileExistsError(f"{run_dir} already holds a run: pass resume=True (--resume) or another run_dir")
    if has_checkpoint and json.loads((run_dir / "config.json").read_text()) != resolved:
        raise ValueError(f"{run_dir}: the saved config differs from this one; cannot resume")
    atomic_write_text(run_dir / "config.json", json.dumps(resolved, indent=1))
    return has_checkpoint


@dataclass
class Counters:
    """A run's progress; every checkpoint's metadata holds it (with the replay RNG state)."""

    updates: int = 0
    """Updates done."""
    episodes: int = 0
    """Online episodes finished."""
    online_transitions: int = 0
    """Online act steps added to the replay."""
    env_episode: int = 0
    """Training episodes started (the next one's seed index)."""
    demo_transitions: int = 0
    """Demo transitions the replay was filled with."""
    successes: list[float] = field(default_factory=list)
    """Outcomes of the latest `agents.online.SUCCESS_WINDOW` online episodes."""
    wall_s: float = 0.0
    """Seconds spent in the update loop, over resumes."""
    finished: bool = False
    """All updates done."""


class Trainer:
    """One run's learner (stack, replay, online runner) and bookkeeping; `train` calls its steps in order."""

    def __init__(self, cfg: MethodConfig, prof: Profile, run_dir: Path, replay_rng: np.random.Generator,
                 device: str, callback: Callable[[str, dict], None] | None):
        self.cfg, self.prof, self.run_dir, self.replay_rng, self.callback = cfg, prof, run_dir, replay_rng, callback
        self.stack = Stack(cfg)
        self.stack.build(training=True, device=device)
        self.replay = PrioritizedReplayBuffer(self.stack.replay_elements(), cfg.replay_capacity, cfg.replay_alpha,
                                              cfg.replay_beta, rng=replay_rng)
        self.counters = Counters()
        self.env = self.online_env = self.runner = self.log = self.bar = self.keyframes = None
        self.task, self.demo_root = "", DEFAULT_ROOT
        self.clock = time.time()

    def fill(self, task: str, episodes: list, demo_rng: np.random.Generator, demo_root=DEFAULT_ROOT) -> None:
        """Open the envs (one renders what fixed cameras see of the demos, cached beside them (`demos.views`),
        and, at the profile's `num_envs` 1, runs the online episodes; more envs get their own) and add the demo
        transitions."""
        self.task, self.demo_root = task, demo_root
        n = self.prof.num_envs
        if (self.cfg.online and n == 1) or not self.cfg.active:
            self.env = make_env(task, self.cfg.camera_set)
        if self.cfg.online:
            self.online_env = self.env if n == 1 else make_env(task, self.cfg.camera_set, n)
        views = None if self.cfg.active else demo_views(self.env, task, demo_root)
        self.counters.demo_transitions = fill_demos(self.stack, self.replay, episodes, demo_rng, views)
        if self.cfg.demo_keyframes and episodes:  # the demonstrator's own decisions beside every prioritised batch
            self.keyframes = PrioritizedReplayBuffer(self.stack.replay_elements(),
                                                     sum(len(ep.pose_actions) for ep in episodes), rng=self.replay_rng)
            fill_demos(self.stack, self.keyframes, episodes, np.random.default_rng(demo_rng.integers(2**32)), views,
                       augmented=False)

    def restore(self) -> None:
        """Weights, optimisers, the torch and replay RNGs and the counters from the run's checkpoint."""
        tensors, meta = read_checkpoint(self.run_dir)
        torch.set_rng_state(tensors.pop("rng.torch"))
        self.stack.load_state_dict(tensors)
        self.replay_rng.bit_generator.state = meta.pop("replay_rng")
        self.counters = Counters(**{**asdict(self.counters), **meta})

    def start(self, base_seed: int, log: MetricsLog, progress: bool, name: str) -> None:
        """The online runner (env seeds `base_seed` + k, from the counters on), the log and the progress bar."""
        c = self.counters
        if self.cfg.online:
            seeds = (base_seed + k for k in range(c.env_episode, 10**9))
            self.runner = OnlineRunner(self.online_env, self.stack, seeds, deterministic=self.cfg.explore_std == 0)
            self.runner.successes.extend(c.successes)
            self.runner.episodes = c.episodes
        self.log = log
        if progress:
            from tqdm import tqdm
            self.bar = tqdm(total=self.cfg.updates, initial=c.updates, desc=name, unit="upd", dynamic_ncols=True)
        self.clock = time.time() - c.wall_s

    def collect(self) -> None:
        """Online act steps while the replay is short of warm-up or above the replay ratio."""
        c, cfg, runner = self.counters, self.cfg, self.runner
        while runner is not None and (len(self.replay) < cfg.warmup or cfg.batch_size * (c.updates + 1)
                                      > cfg.replay_ratio * max(c.online_transitions, 1)):
            started = runner.started
            for episode in runner.step():
                self.replay.add(*self.stack.n_step_rows(*episode))
                c.online_transitions += len(episode[1])
            c.env_episode += runner.started - started
            if runner.episode_logs:
                c.episodes, c.successes = runner.episodes, list(runner.successes)
            for k, row in enumerate(runner.episode_logs, start=runner.episodes - len(runner.episode_logs) + 1):
                self.log.write({"update": c.updates, "episode": k, **row})
            runner.episode_logs = []
        if len(self.replay) < cfg.warmup:
            raise RuntimeError(f"{cfg.name}: {len(self.replay)} transitions (< warmup {cfg.warmup}) "
                               "and no online episodes")

    def update(self) -> dict[str, float]:
        """One update of the stack on a prioritised batch (and `demo_keyframes` uniform keyframe rows beside it); the
        prioritised rows' priorities follow their TD errors."""
        n = self.cfg.batch_size
        batch = self.replay.sample(n)
        if self.keyframes is not None:
            extra = self.keyframes.sample(self.cfg.demo_keyframes)
            batch = {k: torch.cat([v, extra[k]]) for k, v in batch.items()}
        logs = self.stack.update(self.counters.updates, batch)
        if self.stack.priorities is not None:
            self.replay.update_priorities(batch["indices"][:n], self.stack.priorities.detach().cpu()[:n])
        self.counters.updates += 1
        self.counters.wall_s = time.time() - self.clock
        return logs

    def log_update(self, logs: dict[str, float]) -> None:
        """A metrics row every `log_every` updates (and at the last), the progress bar, then the caller's callback."""
        c = self.counters
        rate = float(np.mean(c.successes)) if c.successes else math.nan
        if c.updates % self.prof.log_every == 0 or c.updates == self.cfg.updates:
            self.log.write({"update": c.updates, "episode": c.episodes,
                            "train/online_transitions": c.online_transitions, "train/replay": len(self.replay),
                            "train/success_rate": rate, "train/wall_s": c.wall_s, **logs})
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(episodes=c.episodes, success=f"{rate:.2f}")
        self._event("update")

    def checkpoint(self, force: bool = False) -> None:
        """Write the checkpoint every `checkpoint_every` updates, at the last, at the profile's `eval_at` counts
        (also kept as `kept_checkpoint(updates)`), or when forced."""
        c = self.counters
        keep = c.updates in self.prof.eval_at and c.updates < self.cfg.updates
        if force or keep or c.updates % self.prof.checkpoint_every == 0 or c.updates == self.cfg.updates:
            c.finished = c.updates == self.cfg.updates
            state = self.stack.state_dict()
            save_checkpoint(self.run_dir, state, asdict(c), self.replay_rng)
            if keep:
                save_checkpoint(self.run_dir, state, asdict(c), self.replay_rng, kept_checkpoint(c.updates))
            if self.prof.fit_heldout and (keep or c.finished):
                self.log_fit()
            self._event("checkpoint")

    def log_fit(self) -> None:
        """A metrics row of how the greedy layers fit the training demos and held-out ones (`fit.fit_scores`)."""
        began = time.time()
        scores = fit_scores(TrainedPolicy(self.stack), self.task, self.cfg.demos, self.demo_root, self.prof.fit_heldout)
        self.log.write({"update": self.counters.updates, **scores, "fit/seconds": time.time() - began})

    def _event(self, event: str) -> None:
        """Tell the caller's callback (which may raise to stop the run)."""
        if self.callback is not None:
            self.callback(event, asdict(self.counters))

    def close(self) -> None:
        """Close the progress bar, the log and the envs."""
        if self.bar is not None:
            self.bar.close()
        if self.log is not None:
            self.log.close()
        if self.online_env is not None and self.online_env is not self.env:
            self.online_env.close()
        if self.env is not None:
            self.env.close()


def train(task: str, method: str, seed: int = 0, profile: str | Profile = "quick", run_dir: str | Path | None = None,
          resume: bool = False, use_wandb: bool = False, demo_root: str | Path = DEFAULT_ROOT,
          device: str | None = None, progress: bool = True,
          callback: Callable[[str, dict], None] | None = None) -> Path:
    """Train `method` on `task`; returns the run directory (see the module docstring).

    `callback(event, counters)` is called after every update (`"update"`) and checkpoint
    (`"checkpoint"`); an exception it raises stops the run (tests use it to simulate a kill).
    """
    began = time.time()
    tasks.env_id(task)
    cfg, prof = resolve(method, profile), get_profile(profile)
    name = f"{task}__{cfg.name}__{seed}__{prof.name}"
    run_dir = Path(run_dir or run_directory(RUNS_ROOT, prof.name, task, cfg.name, seed))
    resolved = run_config(task, method, seed, profile)
    restore = open_run(run_dir, resolved, resume)
    if restore and read_checkpoint(run_dir)[1].get("finished"):
        return run_dir
    torch.manual_seed(seed)  # seeding: once, here
    demo_rng, replay_rng = (np.random.default_rng([seed, k]) for k in (1, 2))
    trainer = Trainer(cfg, prof, run_dir, replay_rng, device or default_device(), callback)
    try:
        trainer.fill(task, demo_episodes(task, cfg.demos, demo_root), demo_rng, demo_root)
        if restore:
            trainer.restore()
        log = MetricsLog(run_dir, trainer.counters.updates if restore else None,
                         wandb_run(run_dir, name, resolved) if use_wandb else None)
        trainer.start(TRAIN_SEED_OFFSET * (seed + 1), log, progress, name)
        log.write({"update": trainer.counters.updates, "episode": trainer.counters.episodes,
                   "train/setup_s": time.time() - began, "train/demo_transitions": trainer.counters.demo_transitions})
        while trainer.counters.updates < cfg.updates:
            trainer.collect()
            trainer.log_update(trainer.update())
            trainer.checkpoint()
        if not (run_dir / CHECKPOINT).exists():
            trainer.checkpoint(force=True)
    finally:
        trainer.close()
    return run_dir
