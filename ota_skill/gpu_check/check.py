"""The GPU check's runner: each part in a child process under its time limit, the report rewritten after every part.

What the check runs, in which order, and what it skips without a GPU that renders: the package's docstring
(`ota_skill.gpu_check`); the parts' measurements: `ota_skill.gpu_check.measurements`.
"""
from __future__ import annotations

import datetime
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass, field
from pathlib import Path

from ota_skill.gpu_check.measurements import METHOD, TASK, YARDSTICK
from ota_skill.utils.files import atomic_write_text

GPU_COUNTS = (1, 16, 64, 256)
"""num_envs of the throughput rows on a GPU."""
GPU_UPDATES, CPU_UPDATES = 20, 3
"""Training updates of the check's run on a GPU (`paper` profile) and with --cpu (`smoke`) [updates]."""
LIMITS_S = {"probe": 90, "pytest_gpu": 150, "throughput": 90, "training": 240, "agents": 90, "evaluation": 150}
"""Time limit of one child process per part kind [s]; each is also cut to what is left of --budget-s."""
EVALUATION_RUNS = {True: ((1, 8), (16, 100), (64, 100)), False: ((1, 1),)}
"""(num_envs, episodes) of the evaluation part: the 100-episode protocol at 16 and 64 envs on a GPU, beside a few
episodes one at a time; one episode on the CPU."""
RESERVE_S = 180
"""Budget kept for training and the agents bench while throughput rows run [s]."""
BUDGET_S = {True: 520.0, False: 400.0}
"""Default wall-time budget of all parts on a GPU (a 600 s device call, install included) / with --cpu [s]."""
RESULT_MARK = "GPU_CHECK_RESULT "
"""Prefix of the one stdout line in which a child process hands back its JSON result."""
TAIL_CHARS = 3000
"""Characters of a failed child's output kept in the report."""
PACKAGE_PARENT = Path(__file__).resolve().parents[2]
"""The folder holding the `ota_skill` package: a checkout's root (or, installed, its site-packages)."""


# -- the parent: children, limits, the report ----------------------------------------------------------
def throughput_table(parts: dict) -> list[dict]:
    """One row per num_envs: our observe / act and the yardstick's step, in env steps per second, with ratios."""
    rows = []
    counts = sorted({p["result"]["num_envs"] for p in parts.values() if p.get("kind") == "throughput"
                     and p["status"] == "ok"})
    for n in counts:
        ours = parts.get(f"throughput/{TASK}/{n}", {}).get("result") or {}
        yard = parts.get(f"throughput/{YARDSTICK}/{n}", {}).get("result") or {}
        row = {"num_envs": n, "observe_env_steps_per_s": ours.get("observe_env_steps_per_s"),
               "act_env_steps_per_s": ours.get("act_env_steps_per_s"),
               "yardstick_env_steps_per_s": yard.get("env_steps_per_s"), "obs_mode": ours.get("obs_mode")}
        if ours and yard:
            row["observe_s_over_yardstick_step_s"] = ours["observe_s"] / yard["step_s"]
            row["act_s_over_yardstick_step_s"] = ours["act_s"] / yard["step_s"]
        rows.append(row)
    return rows


@dataclass
class Child:
    """What one child process left: status (ok, error, timeout), seconds, its JSON result or its output's tail."""

    status: str
    seconds: float
    result: dict | None = None
    tail: str = ""


def run_child(argv: list[str], limit_s: float, cwd: str | None = None, env: dict | None = None,
              marked: bool = True) -> Child:
    """Run argv in its own process group for at most `limit_s`; with `marked`, its last `RESULT_MARK` line is the
    result (none: an error), else exit status 0 is ok and 1 is `failed` (pytest's convention)."""
    start = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    try:
        output, _ = proc.communicate(timeout=max(limit_s, 1))
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        output, _ = proc.communicate()
        return Child("timeout", time.perf_counter() - start, tail=(output or "")[-TAIL_CHARS:])
    seconds = time.perf_counter() - start
    results = [line[len(RESULT_MARK):] for line in output.splitlines() if line.startswith(RESULT_MARK)]
    if proc.returncode == 0 and (results or not marked):
        return Child("ok", seconds, json.loads(results[-1]) if results else None)
    status = "failed" if proc.returncode == 1 and not marked else "error"
    return Child(status, seconds, tail=f"exit status {proc.returncode}\n{output[-TAIL_CHARS:]}")


def pytest_summary(junit: Path) -> dict:
    """Counts (tests, failures, errors, skipped), time and the failed tests' names from a JUnit XML file."""
    root = ElementTree.parse(junit).getroot()
    suite = root if root.tag == "testsuite" else root.find("testsuite")
    out = {k: int(suite.get(k, 0)) for k in ("tests", "failures", "errors", "skipped")}
    out["seconds"] = float(suite.get("time", 0))
    out["passed"] = out["tests"] - out["failures"] - out["errors"] - out["skipped"]
    out["failed"] = [f"{c.get('classname')}::{c.get('name')}" for c in suite.iter("testcase")
                     if c.find("failure") is not None or c.find("error") is not None]
    return out


@dataclass
class Check:
    """The run: its settings, the parts done so far and the report file they are written to."""

    gpu: bool
    out: Path
    budget_s: float
    repo: Path
    demo_dir: str
    updates: int
    install: dict | None = None
    started: float = field(default_factory=time.time)
    parts: dict = field(default_factory=dict)
    skipped: list = field(default_factory=list)

    def remaining(self) -> float:
        """Seconds left of the budget."""
        return self.budget_s - (time.time() - self.started)

    def child_env(self) -> dict:
        """The environment of a child: this package (and the checkout) first on PYTHONPATH."""
        paths = [str(PACKAGE_PARENT), *filter(None, [os.environ.get("PYTHONPATH")])]
        return {**os.environ, "PYTHONPATH": os.pathsep.join(paths), "PYTHONUNBUFFERED": "1"}

    def skip(self, name: str, reason: str) -> None:
        """Record a part that did not run, and why."""
        self.parts[name] = {"status": "skipped", "reason": reason}
        self.skipped.append({"part": name, "reason": reason})
        self.write()

    def run(self, name: str, kind: str, argv: list[str] | None = None, reserve_s: float = 0, **kwargs) -> dict | None:
        """Run one part in a child within its limit and what the budget leaves; record it; its result or None.

        Without `argv` the child is `measurements.PARTS[kind](**kwargs)`; with it, a command whose exit
        status is the result.
        """
        limit = min(LIMITS_S[kind], self.remaining() - reserve_s)
        if limit < 10:
            self.skip(name, f"the {self.budget_s:.0f} s budget was spent" + (" (rest kept for training)"
                                                                           if reserve_s else ""))
            return None
        command = argv or [sys.executable, "-m", "ota_skill.gpu_check", "--part", kind, "--kwargs", json.dumps(kwargs)]
        child = run_child(command, limit, cwd=str(self.repo), env=self.child_env(), marked=argv is None)
        self.parts[name] = {"kind": kind, "status": child.status, "seconds": round(child.seconds, 2),
                            "limit_s": round(limit), "result": child.result}
        if child.tail:
            self.parts[name]["tail"] = child.tail
        if child.status != "ok":
            self.skipped.append({"part": name, "reason": f"{child.status} after {child.seconds:.0f} s "
                                                         f"(limit {limit:.0f} s); see parts[{name!r}].tail"})
        self.write()
        return child.result

    def write(self) -> None:
        """The report as it stands, written atomically."""
        report = {"mode": "gpu" if self.gpu else "cpu", "task": TASK, "method": METHOD,
                  "started": datetime.datetime.fromtimestamp(self.started, datetime.UTC).isoformat(
                      timespec="seconds"), "wall_s": round(time.time() - self.started, 1), "budget_s": self.budget_s,
                  "install": self.install, "throughput": throughput_table(self.parts), "parts": self.parts,
                  "skipped": self.skipped}
        atomic_write_text(self.out, json.dumps(report, indent=1, default=str) + "\n")


def _run_pytest(check: Check) -> None:
    """``pytest -m gpu`` over the checkout's tests, its counts read from a JUnit XML file."""
    with tempfile.TemporaryDirectory() as tmp:
        junit = Path(tmp) / "junit.xml"
        check.run("pytest_gpu", "pytest_gpu", [sys.executable, "-m", "pytest", "-m", "gpu", "-q", "-p",
                                               "no:cacheprovider", f"--junitxml={junit}", str(check.repo / "tests")])
        if junit.exists():
            check.parts["pytest_gpu"]["result"] = pytest_summary(junit)
            check.write()


def run_check(check: Check) -> dict:
    """Every part in order (see the module docstring); returns the final report."""
    if check.install is None:
        check.skipped.append({"part": "install", "reason": "--cpu: runs in this machine's environment"
                              if not check.gpu else "no install report given (--install-report)"})
    probe = check.run("probe", "probe")
    if probe is None or (check.gpu and not probe["cuda"]):
        reason = "the probe failed (see parts['probe'].tail)" if probe is None else "no CUDA device: run with --cpu"
        for name in ("pytest_gpu", "throughput", "training", "agents"):
            check.skip(name, reason)
        return json.loads(check.out.read_text())
    render = probe.get("gpu_render") if check.gpu else probe.get("cpu_render")
    if not render:
        check.skipped.append({"part": "rendering", "reason": "no render device that renders " + (
            "on the GPU (no NVIDIA Vulkan driver? see probe.result.render_summary)" if check.gpu else
            "on this CPU (Vulkan loader / Mesa lavapipe >= 24.3)") + ": throughput on state observations"})
    if not (check.repo / "tests").is_dir():
        check.skip("pytest_gpu", f"no tests/ under {check.repo} (not a checkout)")
    else:
        _run_pytest(check)
    for n in GPU_COUNTS if check.gpu else (1,):
        for env in (TASK, YARDSTICK):
            check.run(f"throughput/{env}/{n}", "throughput", reserve_s=RESERVE_S, env=env, num_envs=n, gpu=check.gpu,
                      render=bool(render))
    if render:
        check.run("training", "training", gpu=check.gpu, updates=check.updates, demo_dir=check.demo_dir)
    else:
        check.skip("training", "needs rendered RGB-D (demos and online episodes) and there is no render device")
    if (check.repo / "benchmarks" / "bench_agents.py").exists():
        check.run("agents", "agents", gpu=check.gpu, repo=str(check.repo))
    else:
        check.skip("agents", f"no benchmarks/bench_agents.py under {check.repo} (not a checkout)")
    for n, episodes in EVALUATION_RUNS[check.gpu]:
        if render:
            check.run(f"evaluation/{n}", "evaluation", gpu=check.gpu, num_envs=n, episodes=episodes)
        else:
            check.skip(f"evaluation/{n}", "the protocol renders RGB-D and there is no render device")
    check.write()
    return json.loads(check.out.read_text())
