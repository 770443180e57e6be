"""`pr_report`: what the pull-request check says about a submission folder, as Markdown.

It runs `validate.validate` (the manifest, the weights, one reset / observe / act per declared task), then where
every check passed a smoke evaluation (`SMOKE`: one episode of one seed per declared task, public seeds) through
`evaluation.evaluate_submission` and so through the isolated policy process; the rows it gets are shown and never
written (its per-episode records go to a temporary folder). The Markdown is the job summary and the comment of
`.github/workflows/submission*.yml`; nothing here writes `results.csv`.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from ota_skill.names import TASK_TITLES
from ota_skill.submissions.errors import SubmissionError
from ota_skill.submissions.remote import Limits
from ota_skill.submissions.validate import validate

SMOKE = {"profile": "smoke", "episodes": 1, "seeds": 1}
"""The smoke protocol of a pull request's check: a profile name for its run ids, episodes per seed, seeds."""
VALID, INVALID = "valid", "invalid"
"""A report's verdicts (the label the comment workflow sets)."""


@dataclass(frozen=True)
class PrReport:
    """A submission folder's verdict and its report in Markdown."""

    folder: Path
    verdict: str
    markdown: str

    @property
    def ok(self) -> bool:
        """Whether the submission validated and its smoke evaluation ran."""
        return self.verdict == VALID


def smoke_table(rows: list[dict]) -> str:
    """Per task: SR, EL and how its episodes ended, from the smoke evaluation's rows."""
    lines = ["| Task | Episodes | SR | EL | Timeout | Execution failure |", "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {TASK_TITLES[r['task']]} | {r['episodes']} | {r['sr']:.2f} | {r['el']:.1f} | "
                     f"{r['to']:.2f} | {r['ef']:.2f} |")
    return "\n".join(lines)


def _code(text: str) -> str:
    """`text` as a fenced block (a fence inside it broken up)."""
    body = text.replace("```", "` ` `")
    return f"```text\n{body}\n```"


def pr_report(folder: str | Path, tasks: list[str] | None = None, episodes: int = SMOKE["episodes"],
              limits: Limits = Limits()) -> PrReport:
    """Validate the submission in `folder` and, where valid, smoke-evaluate it on `tasks` (default: each declared)."""
    from ota_skill.submissions.evaluation import evaluate_submission
    folder = Path(folder)
    checks = validate(folder, tasks, limits)
    parts = [f"### Validation (`ota-submissions validate {folder.as_posix()}`)", _code(checks.text())]
    rows: list[dict] = []
    if checks.ok:
        with tempfile.TemporaryDirectory(prefix="ota-smoke-") as runs:
            try:
                rows = evaluate_submission(folder, SMOKE["profile"], episodes, SMOKE["seeds"], tasks,
                                           runs_root=runs, limits=limits)[0]
            except SubmissionError as e:
                parts += ["### Smoke evaluation", f"Stopped: {_code(str(e))}"]
        if rows:
            parts += [f"### Smoke evaluation ({episodes} episode{'s' * (episodes > 1)} × {SMOKE['seeds']} seed per "
                      "task, public seeds, through the isolated policy process)",
                      "A check that the policy runs whole episodes, not a score: these rows are not leaderboard "
                      "rows, and `results.csv` is left as it is.", smoke_table(rows)]
    else:
        parts.append("### Smoke evaluation\n\nNot run: the validation found problems (above).")
    verdict = VALID if checks.ok and rows else INVALID
    head = f"## Submission `{folder.name}`: {verdict}"
    return PrReport(folder, verdict, "\n\n".join([head, *parts]) + "\n")
