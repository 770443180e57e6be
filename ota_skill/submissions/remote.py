"""RemotePolicy: a submission's policy run in its own sandboxed process, behind the evaluator's `Policy` interface.

The process (`process.PolicyProcess`) runs in a `sandbox` where one can be made; where none can, a warning
says so and the policy runs without one, except on hidden seeds (``hidden=True``), which then refuse to start,
as they do for a privileged policy (it reads the simulator, and so its seed). The evaluator calls `reset` /
`observe` / `act` as on any policy; each call is sent to the policy process (`worker`) with the observation
cut to what the submission may see (`contract.visible`), and waited for no longer than the step's share of
`Limits`; each returned value is checked against the task's `contract.Contract`. A policy exception, a broken
contract, a time limit passed, or the process dying (a crash, a limit) raises `SubmissionError` naming the
submission, task, episode, step and call, and stops the process; the evaluator then writes nothing.
"""

from __future__ import annotations

import signal
import time
import warnings
import weakref
from dataclasses import dataclass

import numpy as np
import torch

from ota_skill.submissions import sandbox, wire
from ota_skill.submissions.contract import Contract, ContractError, visible
from ota_skill.submissions.errors import SubmissionError, Where
from ota_skill.submissions.manifest import Submission
from ota_skill.submissions.process import PolicyProcess
from ota_skill.submissions.seeds import SALT_VARIABLE

MAX_REPLY_BYTES = 1 << 20
"""The largest reply a policy process may send (a viewpoint or target is a few bytes)."""


@dataclass(frozen=True)
class Limits:
    """What a policy process may spend."""

    step_seconds: float = 60.0
    """Longest one observe(), act() or reset() call may take (s)."""
    episode_seconds: float = 600.0
    """Longest the calls of one episode may take together (s)."""
    start_seconds: float = 300.0
    """Longest starting the process, importing the submission and building its policy may take (s)."""
    memory_gb: float = 8.0
    """Address-space cap of the policy process (GiB; ``RLIMIT_AS``)."""
    cpu_seconds: float = 14400.0
    """CPU time the policy process may use over one whole evaluation, its own start not counted (s; ``RLIMIT_CPU``)."""
    processes: int = 64
    """Processes and threads the sandboxed policy process may run at once (``RLIMIT_NPROC``)."""
    open_files: int = 256
    """Files the policy process may hold open at once (``RLIMIT_NOFILE``)."""
    file_mb: float = 256.0
    """Largest file the policy process may write (MiB; ``RLIMIT_FSIZE``)."""
    scratch_mb: float = 512.0
    """Size of the sandbox's scratch folder, held in memory (MiB)."""

    def __post_init__(self):
        if min(self.step_seconds, self.episode_seconds, self.start_seconds, self.memory_gb, self.cpu_seconds,
               self.processes, self.open_files, self.file_mb, self.scratch_mb) <= 0:
            raise ValueError(f"every limit must be positive, got {self}")

    def spec(self) -> dict:
        """The rlimits as the worker sets them (`worker.RLIMITS`)."""
        return dict(memory_bytes=int(self.memory_gb * 2 ** 30), cpu_seconds=int(self.cpu_seconds),
                    processes=self.processes, files=self.open_files, file_bytes=int(self.file_mb * 2 ** 20))

    def hint(self, error: str) -> str:
        """The limit an error of the policy's ran into, in words ('' when none did)."""
        hints = {"MemoryError": f"the policy process may use at most {self.memory_gb:g} GiB",
                 "can't allocate memory": f"the policy process may use at most {self.memory_gb:g} GiB",
                 "File too large": f"a file the policy process writes may hold at most {self.file_mb:g} MiB",
                 "No space left on device": f"its scratch folder holds at most {self.scratch_mb:g} MiB",
                 "Too many open files": f"the policy process may hold at most {self.open_files} files open",
                 "Resource temporarily unavailable": f"the policy process may run at most {self.processes} "
                                                     f"processes and threads"}
        return next((f" ({hint})" for cause, hint in hints.items() if cause in error), "")


def _death(exitcode: int | None, limits: Limits) -> str:
    """Why a process ended, in words."""
    if exitcode is None:
        return "it stopped answering"
    if exitcode < 0:
        name = signal.Signals(-exitcode).name
        hint = {"SIGKILL": " (the system kills a process that runs out of memory so)",
                "SIGXCPU": f" (past its CPU-time limit of {limits.cpu_seconds:g} s)"}.get(name, "")
        return f"it was killed by {name}{hint}"
    return f"it exited with code {exitcode}"


class UnsandboxedWarning(UserWarning):
    """A policy runs without a sandbox: it can read and write what the evaluator can."""


class RemotePolicy:
    """A submission's policy for one task at a time in a separate process; `Policy` for the evaluator."""

    def __init__(self, sub: Submission, task: str, limits: Limits = Limits(), contract: Contract | None = None, *,
                 hidden: bool = False):
        self.sub, self.limits, self.hidden = sub, limits, hidden
        self.camera_set = sub.camera_set
        if hidden and sub.privileged:
            raise SubmissionError("a privileged policy reads the simulator, and so its episode seeds: it is evaluated "
                                  f"on the public seeds only (unset {SALT_VARIABLE})", Where(sub.name))
        self._process = None
        self._target(task, contract)
        self._start()

    def _target(self, task: str, contract: Contract | None = None) -> None:
        """Aim at a declared task: its contract, no env bound, episode counting from the start."""
        if task not in self.sub.tasks:
            raise SubmissionError(f"does not declare task {task!r} (it declares {list(self.sub.tasks)})",
                                  Where(self.sub.name))
        self.task, self.contract, self.env = task, contract or Contract.of_task(task), None
        self.episode, self.step = -1, 0
        self._episode_used = 0.0
        """Seconds the policy's calls of this episode have taken so far (the evaluator's own time not counted)."""

    def retarget(self, task: str) -> None:
        """A fresh policy for another declared task, in the same process (a new one if it was stopped)."""
        self._target(task)
        if self.alive:
            self.rebuild()
        else:
            self._start()

    @property
    def alive(self) -> bool:
        """Whether the policy process runs."""
        return self._process is not None and self._process.is_alive()

    def _sandboxed(self) -> bool:
        """Whether the process can run in a sandbox here; without one, a warning, or (hidden seeds) a refusal."""
        reason = sandbox.unavailable()
        if reason is None:
            return True
        if self.hidden:
            raise SubmissionError(f"no sandbox can be made on this machine ({reason}); an evaluation on hidden seeds "
                                  "runs only in one (scripts/setup.sh installs bubblewrap)", Where(self.sub.name))
        warnings.warn(f"submission {self.sub.name!r} runs WITHOUT a sandbox ({reason}): its code can read and write "
                      "what you can; evaluate only code you trust so", UnsandboxedWarning, stacklevel=2)
        return False

    # -- the process ----------------------------------------------------------------------------
    def _start(self) -> None:
        """Start the policy process, wait for its import, build the policy for this task."""
        sub = self.sub
        spec = dict(name=sub.name, folder=str(sub.folder.resolve()), entry_point=sub.entry_point,
                    module_file=str(sub.module_file.resolve()), weights=str(sub.weights.resolve()),
                    weights_bytes=np.frombuffer(sub.weights.read_bytes(), np.uint8), privileged=sub.privileged,
                    camera_set=sub.camera_set, **self.limits.spec())
        self._process = PolicyProcess(spec, sub.folder, int(self.limits.scratch_mb * 2 ** 20), self._sandboxed())
        self._conn = self._process.conn
        self._finalizer = weakref.finalize(self, self._process.stop)
        deadline = time.monotonic() + self.limits.start_seconds
        self._receive(Where(sub.name, self.task, call="import"), deadline, "the start limit")
        self.rebuild(deadline)

    def rebuild(self, deadline: float | None = None) -> None:
        """Build a fresh policy for this task in the running process (a new seed's evaluation)."""
        deadline = deadline or time.monotonic() + self.limits.start_seconds
        self._call({"cmd": "build", "task": self.task}, Where(self.sub.name, self.task, call="__init__"),
                   deadline, "the start limit")

    def close(self) -> None:
        """Stop the policy process."""
        self._finalizer()

    # -- the Policy interface ------------------------------------------------------------------
    def bind(self, env) -> None:
        """The evaluator's environment: its ranges become the contract, and a privileged policy's replica
        follows its state."""
        self.env = env
        self.contract = Contract.of_env(env)

    def reset(self) -> None:
        """Start a new episode."""
        self.episode, self.step = self.episode + 1, 0
        self._episode_used = 0.0
        request = {"cmd": "reset"}
        if self.sub.privileged and self.env is not None and not self.hidden:  # (hidden: refused in __init__)
            base = self.env.unwrapped
            request.update(seed=int(base._episode_seed[0]), state=base.get_state_dict())
        self._timed(request, self._where("reset"))

    def observe(self, obs: dict) -> torch.Tensor:
        """Next viewpoint (1, 2), checked."""
        return self._checked("observe", obs, self.contract.check_view)

    def act(self, obs: dict) -> torch.Tensor:
        """Gripper target (1, 8), checked."""
        target = self._checked("act", obs, self.contract.check_pose)
        self.step += 1
        return target

    # -- calls -------------------------------------------------------------------------------
    def _where(self, call: str) -> Where:
        return Where(self.sub.name, self.task, max(self.episode, 0), self.step, call)

    def _budget(self) -> tuple[float, str]:
        """Seconds the next call may take, and which limit that is: the step's, or what is left of the episode's."""
        left = self.limits.episode_seconds - self._episode_used
        if self.limits.step_seconds <= left:
            return self.limits.step_seconds, f"the per-step limit of {self.limits.step_seconds:g} s"
        return max(left, 0.0), f"the per-episode limit of {self.limits.episode_seconds:g} s"

    def _checked(self, call: str, obs: dict, check) -> torch.Tensor:
        """Send a call with the visible observation; the reply checked by `check`."""
        request = {"cmd": call, "obs": visible(obs, self.sub.observations, self.sub.privileged)}
        if self.sub.privileged and self.env is not None:
            request["state"] = self.env.unwrapped.get_state_dict()
        where = self._where(call)
        reply = self._timed(request, where)
        value = reply.get("value")
        try:
            return check(value if value is not None else str(reply.get("type")))
        except ContractError as e:
            self.close()
            raise SubmissionError(str(e), where) from None

    def _timed(self, request: dict, where: Where) -> dict:
        """One call within the episode's budget; its time counts against the episode."""
        seconds, limit = self._budget()
        started = time.monotonic()
        try:
            return self._call(request, where, started + seconds, limit)
        finally:
            self._episode_used += time.monotonic() - started

    def _call(self, request: dict, where: Where, deadline: float, limit: str) -> dict:
        """One request and its reply."""
        if not self._process.is_alive():
            death = _death(self._process.exitcode, self.limits)
            raise SubmissionError(f"the policy process is not running ({death})", where)
        try:
            self._conn.send_bytes(wire.encode(request))
        except (BrokenPipeError, OSError) as e:
            self.close()
            death = _death(self._process.exitcode, self.limits)
            raise SubmissionError(f"the policy process is gone ({e}; {death})", where) from None
        return self._receive(where, deadline, limit)

    def _receive(self, where: Where, deadline: float, limit: str) -> dict:
        """The next reply, or a SubmissionError (time limit passed, process died, malformed reply, policy error)."""
        if not self._conn.poll(max(deadline - time.monotonic(), 0)):
            self.close()
            raise SubmissionError(f"no answer within {limit}; the policy process was stopped "
                                  f"(make the call faster, or look for a loop that never ends)", where)
        try:
            reply = wire.decode(self._conn.recv_bytes(MAX_REPLY_BYTES))
        except (EOFError, OSError) as e:
            self._process.join(5)
            code = self._process.exitcode
            self.close()
            raise SubmissionError(f"the policy process died: {_death(code, self.limits)}"
                                  + (f" ({e})" if str(e) else ""), where) from None
        except wire.WireError as e:
            self.close()
            raise SubmissionError(f"the policy process sent a malformed reply ({e})", where) from None
        if not isinstance(reply, dict) or "ok" not in reply:
            self.close()
            raise SubmissionError("the policy process sent a malformed reply", where)
        if not reply["ok"]:
            self.close()
            error = str(reply.get("error"))
            raise SubmissionError(f"raised {error}{self.limits.hint(error)}", where,
                                  policy_traceback=str(reply.get("traceback")))
        return reply

