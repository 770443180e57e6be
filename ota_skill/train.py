"""``python -m ota_skill.train --task open_drawer --method ours --seed 0 [--profile quick]``: the one trainer.

Every method (`baselines/<method>.json`, `ota_skill.agents.methods`) trains here (paper Sec. V;
docs/method.md sections 2 and 7-8; YARR's `PyTorchTrainRunner` made synchronous):

1. Seed once (torch, and numpy generators derived from the seed for demo jitter, replay sampling and
   the env's training episodes).
2. Fill the prioritised replay with the method's demo transitions (`augment.plan_episode` +
   `augment.demo_rows`), each chain's rows with the method's `n_step` returns (`agents.returns`).
3. Alternate online env steps (NBV observe -> NBP act, auxiliary rewards, one replay row per step, an
   episode's rows added when it ends, with n-step returns along it) and updates, so that
   batch_size * updates / online transitions stays <= `replay_ratio`; no update before `warmup`
   transitions. Soft target updates happen inside every layer update.
4. Every `checkpoint_every` updates write `checkpoint.safetensors` atomically (both layers with target
   nets and Adam state, the torch RNG, and in its metadata the counters and numpy RNG states).

A run directory holds `config.json` (the resolved method config, task, seed, profile), the checkpoint,
`metrics.jsonl` (one JSON object per log row: `update`, `episode`, `losses/...`, `train/...`) and,
with `--wandb`, a wandb run (offline unless logged in; `WANDB_MODE` wins). `--resume` continues from
the checkpoint: weights, optimiser, counters and RNG states come back; the replay is refilled from the
demos (its online part is not checkpointed: at the paper's scale it is tens of GB), and metrics rows
newer than the checkpoint are dropped. `load_policy(run_dir)` gives the evaluation-facing `TrainedPolicy`.

Profiles (`ota_skill.profiles`) override the scale fields of a method config and may scale its learning
rates: `paper` (the released settings; for a CUDA GPU), `quick` (the CPU default, about 2 minutes for one
task and method) and `smoke` (seconds of learning, for tests).
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch
from safetensors import safe_open
from safetensors.torch import load_file, save_file

from ota_skill import tasks
from ota_skill.agents import augment, losses
from ota_skill.agents.discretise import discrete_euler_to_quaternion
from ota_skill.agents.methods import MethodConfig, load_method
from ota_skill.agents.online import OnlineRunner
from ota_skill.agents.replay import PrioritizedReplayBuffer
from ota_skill.agents.stack import Stack, TrainedPolicy
from ota_skill.demos.collection import collect
from ota_skill.demos.storage import DEFAULT_ROOT, DemoStore
from ota_skill.utils.files import atomic_path, atomic_write_text
from ota_skill.profiles import PROFILES, Profile, get_profile
from ota_skill.sim.executor import rotation_error
from ota_skill.versions import task_version, training_version


TRAIN_SEED_OFFSET = 1_000_000
"""Training episodes of run seed s use env seeds TRAIN_SEED_OFFSET * (s + 1) + k, far from demo seeds (0, 1, ...)."""
CHECKPOINT = "checkpoint.safetensors"
"""File name of the latest checkpoint in a run directory."""


def resolve(method: str | MethodConfig, profile: str | Profile) -> MethodConfig:
    """The method config at a profile's scale."""
    p = get_profile(profile)
    cfg = load_method(method) if isinstance(method, str) else method
    cfg = replace(cfg, **{"nbv_lr": cfg.nbv_lr * p.lr_scale, "nbp_lr": cfg.nbp_lr * p.lr_scale, **p.overrides})
    return replace(cfg, demos=min(cfg.demos, p.max_demos)) if p.max_demos is not None else cfg


def default_device() -> str:
    """CUDA when available, else CPU."""
    return "cuda" if torch.cuda.is_available() else "cpu"


TRAIN_OBS_MODE = "rgb+depth"
"""What training renders: the agents read RGB-D only (segmentation would cost a second picture per camera)."""


def make_env(task: str, camera_set: str, num_envs: int = 1):
    """A training/rendering env of a task and camera set (CPU rendering without CUDA; more than one env: the GPU
    simulation)."""
    kwargs = {} if torch.cuda.is_available() else {"render_backend": "cpu"}
    if num_envs > 1:
        kwargs.update(num_envs=num_envs, sim_backend="physx_cuda")
    return tasks.make(task, camera_set=camera_set, obs_mode=TRAIN_OBS_MODE, **kwargs)


# -- demos -> replay ----------------------------------------------------------------------------------
def augment_config(cfg: MethodConfig) -> augment.AugmentConfig:
    """The demo sampling of a method."""
    return augment.AugmentConfig(enabled=cfg.augmentation, every_n=cfg.augment_every_n, roi_jitter=cfg.roi_jitter,
                                 sweeps=cfg.active)


def demo_episodes(task: str, count: int, root=DEFAULT_ROOT, first_seed: int = 0) -> list:
    """The successful demos among seeds first_seed .. first_seed + count - 1 (recorded when missing)."""
    if count == 0:
        return []
    collect(task, count, first_seed=first_seed, root=root, quiet=True)
    store = DemoStore(task, task_version(tasks.env_class(task)), root)
    return [ep for s in range(first_seed, first_seed + count) if (ep := store.read(s)).success]


def fill_demos(stack: Stack, replay: PrioritizedReplayBuffer, episodes: list, rng: np.random.Generator,
               env=None) -> int:
    """Add every demo's planned transitions (with the method's n-step returns) to the replay; returns how many."""
    added = 0
    for ep in episodes:
        plan = augment.plan_episode(ep, augment_config(stack.config), rng)
        replay.add(*stack.n_step_rows(*augment.demo_rows(stack, ep, plan, env)))
        added += len(plan)
    return added


# -- run directory -----------------------------------------------------------------------------------
def save_checkpoint(run_dir: Path, stack: Stack, counters: dict, replay_rng: np.random.Generator) -> None:
    """Both layers, the torch RNG and (metadata) counters + replay RNG state, in one atomically replaced file."""
    tensors = {k: v.detach().contiguous().cpu() for k, v in stack.state_dict().items()}
    tensors["rng.torch"] = torch.get_rng_state()
    meta = {"trainer": json.dumps({**counters, "replay_rng": replay_rng.bit_generator.state})}
    with atomic_path(run_dir / CHECKPOINT) as tmp:
        save_file(tensors, str(tmp), metadata=meta)


def read_checkpoint(run_dir: Path) -> tuple[dict[str, torch.Tensor], dict]:
    """Tensors and trainer state of a run's checkpoint."""
    path = Path(run_dir) / CHECKPOINT
    with safe_open(str(path), framework="pt") as f:
        meta = json.loads(f.metadata()["trainer"])
    return load_file(str(path)), meta


class MetricsLog:
    """Appends metrics rows to `metrics.jsonl` (and wandb when enabled); only this class writes logs."""

    def __init__(self, run_dir: Path, keep_until: int | None, wandb_run=None):
        self.path, self.wandb = run_dir / "metrics.jsonl", wandb_run
        if keep_until is not None and self.path.exists():
            rows = [r for r in (json.loads(x) for x in self.path.read_text().splitlines() if x.strip())
                    if r.get("update", 0) <= keep_until]
            atomic_write_text(self.path, "".join(json.dumps(r) + "\n" for r in rows))
        elif keep_until is None and self.path.exists():
            self.path.unlink()
        self.file = open(self.path, "a")

    def write(self, row: dict) -> None:
        """Append one row (NaN written as null)."""
        row = {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
        self.file.write(json.dumps(row) + "\n")
        self.file.flush()
        if self.wandb is not None:
            self.wandb.log({k: v for k, v in row.items() if k != "update" and v is not None}, step=row["update"])

    def close(self) -> None:
        """Close the file and finish the wandb run."""
        self.file.close()
        if self.wandb is not None:
            self.wandb.finish()


def _wandb_run(run_dir: Path, name: str, config: dict):
    """A wandb run: online when logged in, else offline; `WANDB_MODE` (e.g. disabled) wins."""
    import wandb

    logged_in = bool(os.environ.get("WANDB_API_KEY")) or "api.wandb.ai" in (
        (Path.home() / ".netrc").read_text() if (Path.home() / ".netrc").exists() else "")
    mode = os.environ.get("WANDB_MODE") or ("online" if logged_in else "offline")
    return wandb.init(project="ota-skill", name=name, id=name.replace("/", "_"), dir=str(run_dir), config=config,
                      mode=mode, resume="allow")


# -- the trainer -------------------------------------------------------------------------------------
def run_config(task: str, method: str | MethodConfig, seed: int, profile: str | Profile) -> dict:
    """What a run directory's `config.json` records: everything that determines the training run.

    `demo_version` hashes the task and sim code behind the demos, `code_version` the agents, trainer and
    perception code with the resolved config (`ota_skill.versions`).
    """
    cfg = resolve(method, profile)
    return {"task": task, "method": cfg.name, "seed": seed, "profile": get_profile(profile).name,
            "demo_version": task_version(tasks.env_class(task)), "code_version": training_version(cfg.to_dict()),
            "config": cfg.to_dict()}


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
        self.env = self.online_env = self.runner = self.log = self.bar = None
        self.clock = time.time()

    def fill(self, task: str, episodes: list, demo_rng: np.random.Generator) -> None:
        """Open the envs (one re-renders the demos of fixed cameras and, at the profile's `num_envs` 1, runs the
        online episodes; more envs get their own) and add the demo transitions."""
        n = self.prof.num_envs
        if (self.cfg.online and n == 1) or not self.cfg.active:
            self.env = make_env(task, self.cfg.camera_set)
        if self.cfg.online:
            self.online_env = self.env if n == 1 else make_env(task, self.cfg.camera_set, n)
        self.counters.demo_transitions = fill_demos(self.stack, self.replay, episodes, demo_rng, self.env)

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
        """One update of the stack on a prioritised batch; the batch's priorities follow its TD errors."""
        batch = self.replay.sample(self.cfg.batch_size)
        logs = self.stack.update(self.counters.updates, batch)
        if self.stack.priorities is not None:
            self.replay.update_priorities(batch["indices"], self.stack.priorities.detach().cpu())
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
        """Write the checkpoint every `checkpoint_every` updates, at the last, or when forced."""
        c = self.counters
        if force or c.updates % self.prof.checkpoint_every == 0 or c.updates == self.cfg.updates:
            c.finished = c.updates == self.cfg.updates
            save_checkpoint(self.run_dir, self.stack, asdict(c), self.replay_rng)
            self._event("checkpoint")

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
    run_dir, resolved = Path(run_dir or Path("runs") / name), run_config(task, method, seed, profile)
    restore = open_run(run_dir, resolved, resume)
    if restore and read_checkpoint(run_dir)[1].get("finished"):
        return run_dir
    torch.manual_seed(seed)  # seeding: once, here
    demo_rng, replay_rng = (np.random.default_rng([seed, k]) for k in (1, 2))
    trainer = Trainer(cfg, prof, run_dir, replay_rng, device or default_device(), callback)
    try:
        trainer.fill(task, demo_episodes(task, cfg.demos, demo_root), demo_rng)
        if restore:
            trainer.restore()
        log = MetricsLog(run_dir, trainer.counters.updates if restore else None,
                         _wandb_run(run_dir, name, resolved) if use_wandb else None)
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


def load_policy(run_dir: str | Path, device: str | None = None) -> TrainedPolicy:
    """The greedy `TrainedPolicy` of a trained run (its last checkpoint), for the evaluation protocol."""
    run_dir = Path(run_dir)
    resolved = json.loads((run_dir / "config.json").read_text())
    stack = Stack(MethodConfig.from_dict(resolved["config"]))
    stack.build(training=False, device=device or default_device())
    tensors, meta = read_checkpoint(run_dir)
    stack.load_state_dict({k: v for k, v in tensors.items() if ".online." in k})
    return TrainedPolicy(stack, {k: resolved[k] for k in ("task", "method", "seed", "profile")}
                  | {"updates": meta["updates"], "finished": bool(meta.get("finished"))})


# -- demo-action accuracy ----------------------------------------------------------------------------
def rotation_error_deg(bins: torch.Tensor, label_bins: torch.Tensor, resolution_deg: float) -> torch.Tensor:
    """Angle (deg) between the rotations of two sets of Euler bins (N, 3): 0 when equal (to ~0.005 deg: the bins'
    quaternions are float32), 180 at most."""
    q, r = (discrete_euler_to_quaternion(b, resolution_deg).double() for b in (bins, label_bins))
    return torch.rad2deg(rotation_error(q, r))


@torch.no_grad()
def keyframe_accuracy(policy: TrainedPolicy, task: str, seeds: list[int], root=DEFAULT_ROOT) -> dict[str, float]:
    """How often the greedy layers reproduce the keyframe actions of demos `seeds` (raw transitions, no jitter).

    NBP: its input is the post-NBV keyframe view cropped around the true target's depth-0 voxel; scored are
    the position voxel (exact and within one voxel per axis), each rotation bin, all three, the mean angle
    between the chosen and the keyframe rotation (`nbp/rotation_error_deg`), and the gripper.
    Depth 0: the ROI voxel (exact / within one) and, with viewpoint heads, the viewpoint bins. Each score is
    also given apart for the final waypoint (`<layer>/final/<score>`, the rewarded transition) and the
    others (`<layer>/other/<score>`, reached by value only through bootstrapping), with their counts
    (`transitions/final`, `transitions/other`). Chance = one uniform guess.
    """
    stack = policy.stack
    cfg = replace(stack.config, augmentation=False, roi_jitter=0.0, aux_rewards=False)
    env = None if stack.active else make_env(task, cfg.camera_set)
    hits: dict[str, list[torch.Tensor]] = {}
    finals: list[torch.Tensor] = []
    probe = copy.copy(stack)
    probe.config = cfg
    for ep in demo_episodes(task, len(seeds), root, first_seed=min(seeds)):
        if ep.seed not in seeds:
            continue
        plan = augment.plan_episode(ep, augment_config(cfg), np.random.default_rng(0))
        rows, terminal, _ = augment.demo_rows(probe, ep, plan, env)
        finals.append(terminal)
        for layer in (stack.nbv, stack.nbp):
            n, k = layer.layer_config.name, layer.layer_config.keys
            q_map, head_q = layer.layer.online(rows[k.voxels].to(layer.layer.device, torch.float32),
                                               rows[k.proprio].to(layer.layer.device))
            index, bins = losses.argmax_voxel(q_map).cpu(), losses.argmax_heads(head_q, layer.layer_config.head_bins).cpu()
            label_index, label_bins = rows[k.voxel_index], rows[k.head_bins]
            hits.setdefault(f"{n}/voxel", []).append((index == label_index).all(-1))
            hits.setdefault(f"{n}/voxel_within_1", []).append(((index - label_index).abs() <= 1).all(-1))
            for k, head in enumerate(layer.layer_config.head_names):
                hits.setdefault(f"{n}/{head}", []).append(bins[:, k] == label_bins[:, k])
            if n == stack.nbp.layer_config.name:
                hits.setdefault(f"{n}/rotation", []).append((bins[:, :3] == label_bins[:, :3]).all(-1))
                hits.setdefault(f"{n}/rotation_error_deg", []).append(
                    rotation_error_deg(bins[:, :3], label_bins[:, :3], stack.nbp.config.rotation_resolution_deg))
    if env is not None:
        env.close()
    final = torch.cat(finals)
    out = {}
    for key, parts in hits.items():
        h = torch.cat(parts).float()
        layer, score = key.split("/", 1)
        out[key] = float(h.mean())
        for part, mask in (("final", final), ("other", ~final)):
            out[f"{layer}/{part}/{score}"] = float(h[mask].mean()) if mask.any() else math.nan
    s = stack.nbp.layer_config.voxel_size
    out["chance/voxel"], out["chance/voxel_within_1"] = 1 / s**3, (3 / s) ** 3
    r = stack.nbp.layer_config.head_bins[0]
    out["chance/rot_axis"], out["chance/rotation"], out["chance/gripper"] = 1 / r, 1 / r**3, 0.5
    out["transitions"] = float(len(final))
    out["transitions/final"], out["transitions/other"] = float(final.sum()), float((~final).sum())
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m ota_skill.train", description=__doc__.splitlines()[0])
    p.add_argument("--task", required=True, help=f"one of {', '.join(tasks.TASK_IDS)}")
    p.add_argument("--method", required=True, help="a baselines/<method>.json name (ota_skill.names)")
    p.add_argument("--seed", type=int, default=0, help="run seed (default 0)")
    p.add_argument("--profile", default="quick", choices=sorted(PROFILES), help="scale (default quick)")
    p.add_argument("--run-dir", default=None, help="run directory (default runs/<task>__<method>__<seed>__<profile>)")
    p.add_argument("--resume", action="store_true", help="continue the run in --run-dir from its checkpoint")
    p.add_argument("--wandb", action="store_true", help="also log to wandb (offline unless logged in)")
    p.add_argument("--demo-dir", default=str(DEFAULT_ROOT), help="demo cache (default %(default)s)")
    p.add_argument("--device", default=None, help="torch device (default cuda if available, else cpu)")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default torch's)")
    p.add_argument("--accuracy", default=None, metavar="A-B",
                   help="after training, score the keyframe actions of demo seeds A..B; writes accuracy.json")
    args = p.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    try:
        run_dir = train(args.task, args.method, args.seed, args.profile, args.run_dir, args.resume, args.wandb,
                        args.demo_dir, args.device)
    except (ValueError, FileExistsError) as e:
        p.error(str(e))
    print(f"run: {run_dir}")
    if args.accuracy:
        lo, hi = (int(x) for x in args.accuracy.split("-"))
        acc = keyframe_accuracy(load_policy(run_dir, args.device), args.task, list(range(lo, hi + 1)), args.demo_dir)
        atomic_write_text(run_dir / "accuracy.json", json.dumps(acc, indent=1))
        print(json.dumps(acc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
