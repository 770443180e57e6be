"""SubmissionError: what the evaluator raises at the boundary of a submission's code, naming where and what."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Where:
    """Where in an evaluation a submission's call was made: each field None where it does not apply."""

    submission: str
    task: str | None = None
    episode: int | None = None
    step: int | None = None
    call: str | None = None
    """The policy method called (``reset``, ``observe``, ``act``, ``__init__``)."""

    def __str__(self) -> str:
        parts = [f"submission {self.submission!r}"]
        parts += [f"task {self.task!r}"] if self.task is not None else []
        parts += [f"episode {self.episode}"] if self.episode is not None else []
        parts += [f"step {self.step}"] if self.step is not None else []
        parts += [f"{self.call}()"] if self.call is not None else []
        return ", ".join(parts)


class SubmissionError(ValueError):
    """A submission that cannot be evaluated as it is; the message says where, what, and what to fix.

    `policy_traceback` holds the traceback of an exception the policy itself raised (else None).
    """

    def __init__(self, message: str, where: Where | None = None, policy_traceback: str | None = None):
        self.where, self.policy_traceback = where, policy_traceback
        text = f"{where}: {message}" if where is not None else message
        if policy_traceback:
            text += "\n--- the policy's own traceback ---\n" + policy_traceback.rstrip()
        super().__init__(text)
