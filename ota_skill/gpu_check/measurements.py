"""The measurements of the GPU check (`ota_skill.gpu_check`), each run in a child process by `PARTS` name (by
`ota_skill.gpu_check.check`).

`part_probe` (versions, CUDA, SAPIEN's render devices), `part_throughput` (one env at one num_envs: observe
and act steps of `TASK`, or steps of the `YARDSTICK`), `part_training` (a short run of `METHOD` at the check's
profile, `check_profile`) and `part_agents` (the NBP-layer update alone, by ``benchmarks/bench_agents.py``).
Each returns a JSON-able dict; the heavy imports happen inside, so that the parent stays light.
"""

from __future__ import annotations

import json
import math
import os
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

TASK = "press_switch"
"""The OTA task whose env speed and training are measured (the one the tests and smoke runs use)."""
METHOD = "ours"
"""The method trained (it has both layers and the observe phase)."""
YARDSTICK = "PickCube-v1"
"""ManiSkill's env measured beside ours, with one camera of `YARDSTICK_SIZE`."""
YARDSTICK_SIZE = 128
"""Side of the yardstick's RGB-D camera [pixels] (our active camera's too)."""
REPEATS = {"observe": 5, "act": 3, "yardstick": 10}
"""Timed steps per throughput row, after one untimed warm-up step each [steps]."""
CHECK_DEMOS = 2
"""Demos the check's training run records and uses (the update time does not depend on it) [episodes]."""
AGENT_ITERS = {True: 3, False: 1}
"""Timed rounds of the agents bench on a GPU / a CPU (where one width-8 round takes seconds) [rounds]."""


# -- the probe: what this machine offers -------------------------------------------------------------
def parse_device_summary(summary: str) -> list[dict]:
    """The render devices of `sapien.render.get_device_summary()` text: name plus its integer fields."""
    devices = []
    for line in summary.splitlines():
        if line.startswith("GPU:"):
            devices.append({"name": line[4:].strip()})
        elif devices and (m := re.match(r"\s*(\w+):?\s+(-?\d+)\s*$", line)):
            devices[-1][m.group(1)] = int(m.group(2))
    return devices


def renders_on_gpu(devices: list[dict]) -> bool:
    """Whether some render device is a supported Vulkan device on a CUDA GPU (needed by render_backend='gpu')."""
    return any(d.get("Supported", 0) == 1 and d.get("cudaId", -1) >= 0 for d in devices)


def part_probe() -> dict:
    """Versions, CUDA device and SAPIEN's render devices."""
    import importlib.metadata

    import numpy
    import torch

    out = {"python": sys.version.split()[0], "torch": torch.__version__, "numpy": numpy.__version__,
           "cuda": torch.cuda.is_available(), "cpu_count": os.cpu_count()}
    for dist in ("sapien", "mani_skill", "gymnasium"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = None
    if out["cuda"]:
        out["gpu"] = torch.cuda.get_device_name(0)
        out["gpu_memory_gib"] = round(torch.cuda.get_device_properties(0).total_memory / 2**30, 1)
    import sapien.render

    out["render_summary"] = sapien.render.get_device_summary()
    out["render_devices"] = parse_device_summary(out["render_summary"])
    out["gpu_render"] = renders_on_gpu(out["render_devices"])
    out["cpu_render"] = any(d.get("Supported", 0) == 1 for d in out["render_devices"])
    return out


# -- throughput ---------------------------------------------------------------------------------------
def _timed(fn, repeats: int, sync) -> float:
    """Median wall time of fn() over `repeats` calls after one warm-up call [s]."""
    fn()
    sync()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        sync()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def part_throughput(env: str, num_envs: int, gpu: bool, render: bool) -> dict:
    """Seconds per step and env steps per second of `TASK` (observe, act) or the yardstick, at `num_envs`."""
    import gymnasium as gym
    import torch

    import ota_skill.tasks as tasks

    sync = torch.cuda.synchronize if gpu else (lambda: None)
    kwargs = {"num_envs": num_envs, "sim_backend": "physx_cuda" if gpu else "physx_cpu",
              "render_backend": ("gpu" if gpu else "cpu") if render else "none"}
    row = {"env": env, **kwargs}
    start = time.perf_counter()
    if env == YARDSTICK:
        import mani_skill.envs  # noqa: F401  (registers PickCube-v1)
        obs_mode = "rgb+depth" if render else "state"
        e = gym.make(YARDSTICK, obs_mode=obs_mode, sensor_configs={"width": YARDSTICK_SIZE, "height": YARDSTICK_SIZE},
                     **kwargs)
    else:
        obs_mode = "rgb+depth" if render else "state_dict"
        e = tasks.make(env, obs_mode=obs_mode, **kwargs)
    e.reset(seed=list(range(num_envs)))
    sync()
    row.update(obs_mode=obs_mode, make_s=time.perf_counter() - start)
    if env == YARDSTICK:
        zero = e.action_space.sample() * 0
        row["step_s"] = _timed(lambda: e.step(zero), REPEATS["yardstick"], sync)
        row["env_steps_per_s"] = num_envs / row["step_s"]
    else:
        base = e.unwrapped
        tcp0 = base.agent.tcp.pose.raw_pose.clone()
        gripper = torch.ones(num_envs, 1, device=tcp0.device)
        k = iter(range(10**6))
        observe_s, act_s = [], []

        def one_step() -> None:
            """An observe step to a viewpoint of the paper grid, then an act step 5 +- 3 cm above the start."""
            i = next(k)
            view = torch.deg2rad(torch.tensor([[35.0 + 10 * ((i + j) % 3), -120.0 + 12 * ((i + j) % 20)]
                                               for j in range(num_envs)]))
            t0 = time.perf_counter()
            e.step({"view": view})
            sync()
            t1 = time.perf_counter()
            target = tcp0.clone()
            target[:, 2] += 0.05 + 0.03 * math.sin(i)
            e.step({"pose": torch.cat([target, gripper], -1)})
            sync()
            observe_s.append(t1 - t0)
            act_s.append(time.perf_counter() - t1)

        for _ in range(1 + max(REPEATS["observe"], REPEATS["act"])):
            one_step()
        row["observe_s"] = statistics.median(observe_s[1:1 + REPEATS["observe"]])
        row["act_s"] = statistics.median(act_s[1:1 + REPEATS["act"]])
        row["observe_env_steps_per_s"] = num_envs / row["observe_s"]
        row["act_env_steps_per_s"] = num_envs / row["act_s"]
    if gpu:
        row["gpu_peak_memory_gib"] = round(torch.cuda.max_memory_allocated() / 2**30, 2)
    e.close()
    return row


# -- training and the update alone ----------------------------------------------------------------------
def check_profile(gpu: bool, updates: int):
    """The profile of the check's training run: `paper` (GPU) or `smoke` (CPU) for `updates` updates and few demos."""
    from dataclasses import replace

    from ota_skill.training.profiles import get_profile

    base = get_profile("paper" if gpu else "smoke")
    return replace(base, name=f"{base.name}-check", overrides={**base.overrides, "updates": updates},
                   max_demos=min(base.max_demos or CHECK_DEMOS, CHECK_DEMOS), checkpoint_every=updates, log_every=1)


def part_training(gpu: bool, updates: int, demo_dir: str) -> dict:
    """Train `METHOD` on `TASK` for `updates` updates; wall time per update after the first, setup and totals."""
    import torch

    from ota_skill.training.config import resolve
    from ota_skill.training.trainer import train

    profile = check_profile(gpu, updates)
    stamps: list[float] = []
    online: list[int] = []

    def on_event(event: str, counters: dict) -> None:
        """Time every update (the wall time between two includes the online steps collected between them)."""
        if event == "update":
            stamps.append(time.perf_counter())
            online.append(counters["online_transitions"])

    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = train(TASK, METHOD, 0, profile, Path(tmp) / "run", demo_root=demo_dir,
                        device="cuda" if gpu else "cpu", progress=False, callback=on_event)
        rows = [json.loads(x) for x in (run_dir / "metrics.jsonl").read_text().splitlines() if x.strip()]
    cfg = resolve(METHOD, profile)
    out = {"profile": profile.name, "base_profile": "paper" if gpu else "smoke", "updates": len(stamps),
           "width": cfg.width, "batch_size": cfg.batch_size, "demos": cfg.demos, "total_s": time.perf_counter() - start,
           "setup_s": rows[0].get("train/setup_s"), "first_update_at_s": stamps[0] - start if stamps else None}
    if len(stamps) > 1:
        out["seconds_per_update"] = (stamps[-1] - stamps[0]) / (len(stamps) - 1)
        out["online_transitions_per_update"] = (online[-1] - online[0]) / (len(stamps) - 1)
    if gpu:
        out["gpu_peak_memory_gib"] = round(torch.cuda.max_memory_allocated() / 2**30, 2)
    return out


def part_agents(gpu: bool, repo: str) -> dict:
    """`benchmarks/bench_agents.py`'s timings of one NBP-layer update at the check's training scale."""
    import importlib.util

    import torch

    from ota_skill.training.config import resolve

    spec = importlib.util.spec_from_file_location("bench_agents", Path(repo) / "benchmarks" / "bench_agents.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    cfg = resolve(METHOD, check_profile(gpu, 1))
    torch.manual_seed(0)
    t = module.bench(cfg.width, cfg.latent, cfg.batch_size, AGENT_ITERS[gpu], torch.device("cuda" if gpu else "cpu"))
    return {"width": cfg.width, "latent": cfg.latent, "batch_size": cfg.batch_size, "seconds": t,
            "updates_per_s": 1 / t["update"]}


def part_evaluation(gpu: bool, num_envs: int, episodes: int) -> dict:
    """The evaluation protocol (`evaluator.evaluate`) of an untrained `METHOD` stack on `TASK`: `episodes` episodes,
    `num_envs` at a time (more than one: the GPU simulation with partial resets); wall time per episode."""
    from collections import Counter

    import torch

    from ota_skill.agents.stack import Stack, TrainedPolicy
    from ota_skill.evaluation.evaluator import evaluate
    from ota_skill.training.config import resolve

    torch.manual_seed(0)
    stack = Stack(resolve(METHOD, check_profile(gpu, 1)))
    stack.build(training=False, device="cuda" if gpu else "cpu")
    start = time.perf_counter()
    records = evaluate(TrainedPolicy(stack), TASK, 0, episodes, num_envs=num_envs)
    seconds = time.perf_counter() - start
    return {"num_envs": num_envs, "episodes": len(records), "seconds": seconds,
            "seconds_per_episode": seconds / episodes,
            "act_steps": sum(r.length for r in records), "ends": dict(Counter(r.end for r in records)),
            "seeds_in_order": [r.env_seed for r in records] == sorted(r.env_seed for r in records)}


PARTS = {"probe": part_probe, "throughput": part_throughput, "training": part_training, "agents": part_agents,
         "evaluation": part_evaluation}
"""Part kind -> the function a child process runs (keyword arguments from the parent)."""
