"""Community submissions: a folder with a manifest, its code and safetensors weights, evaluated as a trusted
leaderboard takes them.

``python3 -m ota_skill.submissions validate <folder>`` checks one without evaluating it; every
evaluation (``python3 -m ota_skill.bench --submission <folder>``) runs the same checks first. The
modules, each with one job:

- `manifest`: ``submission.json`` read and checked (`Submission`, `read_manifest`), the run-id `fingerprint`;
- `errors`: `SubmissionError`, naming submission, task, episode, step and call;
- `guard`: safetensors weights only, no unpickling while the code loads;
- `contract`: what a policy sees (`visible`) and what it must return (`Contract`);
- `wire`: the pickle-free messages between the evaluator and the policy process;
- `sandbox` / `process`: the policy process's bubblewrap sandbox and allow-listed environment, and starting the
  worker in it (`PolicyProcess`);
- `worker` / `remote`: the policy in its own process (`RemotePolicy`) under time, memory, CPU, process and file
  `Limits`;
- `validate`: one reset / observe / act per declared task, as a report;
- `seeds`: the public or a hidden evaluation seed set;
- `evaluation`: the benchmark protocol on a submission, with progress and resume;
- `export`: a trained run packaged as a non-privileged submission.

`build_policy(sub, task)` is the validated `RemotePolicy` the evaluator uses (`ota_skill.evaluate --submission`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ota_skill.utils.lazy import lazy_names

if TYPE_CHECKING:
    from ota_skill.submissions.errors import SubmissionError, Where
    from ota_skill.submissions.guard import load_weights, no_unpickling
    from ota_skill.submissions.manifest import MANIFEST, Submission, fingerprint, read_manifest
    from ota_skill.submissions.remote import Limits, RemotePolicy

__getattr__ = lazy_names(__name__, {"SubmissionError": ".errors", "Where": ".errors", "load_weights": ".guard",
                                    "no_unpickling": ".guard", "MANIFEST": ".manifest", "Submission": ".manifest",
                                    "fingerprint": ".manifest", "read_manifest": ".manifest", "Limits": ".remote",
                                    "RemotePolicy": ".remote"})
"""The public names load on first use (`ota_skill.utils.lazy`): ``python -m ota_skill.submissions --help`` stays
light."""


def build_policy(sub: Submission, task: str, limits: Limits | None = None, env=None) -> RemotePolicy:
    """A submission's policy for one task, running in its own process under `limits` (default `Limits()`), validated
    first (`validate.validate` on `task`, on `env` when given); SubmissionError with the report when it is not
    valid."""
    from ota_skill.submissions.errors import SubmissionError
    from ota_skill.submissions.guard import load_weights
    from ota_skill.submissions.remote import Limits, RemotePolicy
    from ota_skill.submissions.validate import validate
    limits = limits or Limits()
    load_weights(sub.weights)
    policy = RemotePolicy(sub, task, limits)
    report = validate(sub.folder, [task], limits, {task: env} if env is not None else None, policy)
    if not report.ok:
        policy.close()
        raise SubmissionError("validation failed, nothing evaluated:\n" + report.text())
    policy.retarget(task)
    return policy


__all__ = ["MANIFEST", "Limits", "RemotePolicy", "Submission", "SubmissionError", "Where", "build_policy",
           "fingerprint", "load_weights", "no_unpickling", "read_manifest"]
