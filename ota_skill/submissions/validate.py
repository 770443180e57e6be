"""`validate`: check a submission folder without evaluating it, as a short report.

In order: the manifest (`manifest.read_manifest`: fields, name not taken, tasks, camera set, entry
point file), the weights (safetensors only), then per declared task one episode's first step on the
task's first public evaluation seed: the policy process starts and builds the policy, ``reset``,
``observe`` (active camera sets) and ``act`` answer within their limits and return what the contract
asks (`contract.Contract`: shapes, dtypes, finite values, the viewpoint grid and the workspace). A
manifest or weights problem stops the report; a task's problem is reported and the next task checked.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ota_skill.protocol import eval_seeds
from ota_skill.submissions.errors import SubmissionError
from ota_skill.submissions.guard import load_weights
from ota_skill.submissions.manifest import read_manifest, unknown_tasks
from ota_skill.submissions.remote import Limits, RemotePolicy


@dataclass
class Report:
    """What `validate` found: one line per check, and the problems among them."""

    folder: Path
    lines: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Whether every check passed."""
        return not self.problems

    def add(self, what: str, problem: str | None = None) -> None:
        """One check's line; with a problem, the problem."""
        self.lines.append(f"  {'FAIL' if problem else 'ok  '} {what}" + (f": {problem}" if problem else ""))
        if problem:
            self.problems.append(f"{what}: {problem}")

    def text(self) -> str:
        """The report as printed."""
        verdict = "valid" if self.ok else f"INVALID ({len(self.problems)} problem{'s' * (len(self.problems) > 1)})"
        return "\n".join([f"{self.folder}:", *self.lines, f"{self.folder}: {verdict}"])


def check_task(policy: RemotePolicy, env) -> str:
    """One reset / observe / act of a policy on a built env of its task; what it returned, in words."""
    policy.bind(env)
    obs, _ = env.reset(seed=eval_seeds(0, 1)[0])
    policy.reset()
    said = []
    if env.unwrapped.observe_enabled:
        view = policy.observe(obs)
        obs, *_ = env.step({"view": view})
        said.append(f"observe -> {[round(v, 3) for v in view[0].tolist()]}")
    pose = policy.act(obs)
    said.append(f"act -> {[round(v, 3) for v in pose[0].tolist()]}")
    return ", ".join(said)


def validate(folder: str | Path, task_names: list[str] | None = None, limits: Limits = Limits(),
             envs: Mapping[str, object] | None = None, policy: RemotePolicy | None = None) -> Report:
    """Validate a submission folder (on `task_names`, default all it declares).

    `envs` maps a task to a built env to use (left open), the others are built and closed here; `policy`
    is a running `RemotePolicy` of the same submission to check (left running, retargeted to each task),
    else one is started here and stopped at the end.
    """
    report = Report(Path(folder))
    try:
        sub = read_manifest(folder)
    except SubmissionError as e:
        report.add("manifest", str(e))
        return report
    report.add(f"manifest: {sub.name!r} by {', '.join(sub.authors)}, {len(sub.tasks)} task(s), camera set "
               f"{sub.camera_set!r}, {'privileged' if sub.privileged else 'non-privileged'}")
    try:
        weights = load_weights(sub.weights)
    except SubmissionError as e:
        report.add("weights", str(e))
        return report
    report.add(f"weights: {len(weights)} tensor(s), {sum(w.numel() for w in weights.values())} values (safetensors)")
    selected = list(sub.tasks) if task_names is None else list(task_names)
    if problem := unknown_tasks(selected, sub.tasks):
        report.add("tasks", f"{problem} (the tasks this submission declares)")
        return report
    own_policy = policy is None
    for task in selected:
        env = (envs or {}).get(task)
        own_env = env is None
        try:
            if policy is None:
                policy = RemotePolicy(sub, task, limits)
            else:
                policy.retarget(task)
            if own_env:
                from ota_skill import tasks
                env = tasks.make(task, camera_set=sub.camera_set, render_backend="cpu")
            report.add(f"{task}: {check_task(policy, env)}")
        except SubmissionError as e:
            report.add(task, str(e))
        finally:
            if own_env and env is not None:
                env.close()
    if own_policy and policy is not None:
        policy.close()
    return report
