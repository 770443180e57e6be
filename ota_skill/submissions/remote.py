"""RemotePolicy: a submission's policy run in its own process, behind the evaluator's `Policy` interface.

The evaluator calls `reset` / `observe` / `act` as on any policy; each call is sent to the policy
process (`worker`) with the observation cut to what the submission may see (`contract.visible`), and
waited for no longer than the step's share of `Limits`; each returned value is checked against the
task's `contract.Contract`. A policy exception, a broken contract, a time limit passed, or the process
dying (a crash, the memory cap) raises `SubmissionError` naming the submission, task, episode, step
and call, and stops the process; the evaluator then writes nothing.
"""

from __future__ import annotations

import multiprocessing
import signal
import time
import weakref
from dataclasses import dataclass

import torch

from ota_skill.submissions import wire
from ota_skill.submissions.contract import Contract, ContractError, visible
from ota_skill.submissions.errors import SubmissionError, Where
from ota_skill.submissions.manifest import Submission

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

    def __post_init__(self):
        if min(self.step_seconds, self.episode_seconds, self.start_seconds, self.memory_gb) <= 0:
            raise ValueError(f"every limit must be positive, got {self}")


def _death(exitcode: int | None) -> str:
    """Why a process ended, in words."""
    if exitcode is None:
        return "it stopped answering"
    if exitcode < 0:
        name = signal.Signals(-exitcode).name
        hint = " (the system kills a process that runs out of memory so)" if name == "SIGKILL" else ""
        return f"it was killed by {name}{hint}"
    return f"it exited with code {exitcode}"


class RemotePolicy:
    """A submission's policy for one task at a time in a separate process; `Policy` for the evaluator."""

    def __init__(self, sub: Submission, task: str, limits: Limits = Limits(), contract: Contract | None = None):
        self.sub, self.limits = sub, limits
        self.camera_set = sub.camera_set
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

    # -- the process ----------------------------------------------------------------------------
    def _start(self) -> None:
        """Spawn the policy process, wait for its import, build the policy for this task."""
        sub = self.sub
        spec = dict(name=sub.name, folder=str(sub.folder.resolve()), entry_point=sub.entry_point,
                    module_file=str(sub.module_file.resolve()), weights=str(sub.weights.resolve()),
                    privileged=sub.privileged, camera_set=sub.camera_set,
                    memory_bytes=int(self.limits.memory_gb * 2 ** 30))
        from ota_skill.submissions import worker
        context = multiprocessing.get_context("spawn")
        self._conn, child = context.Pipe()
        self._process = context.Process(target=worker.serve, args=(child, spec), daemon=True,
                                        name=f"ota-submission-{sub.name}")
        self._process.start()
        child.close()
        self._finalizer = weakref.finalize(self, _stop, self._process, self._conn)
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
        if self.sub.privileged and self.env is not None:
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
            raise SubmissionError(f"the policy process is not running ({_death(self._process.exitcode)})", where)
        try:
            self._conn.send_bytes(wire.encode(request))
        except (BrokenPipeError, OSError) as e:
            self.close()
            death = _death(self._process.exitcode)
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
            raise SubmissionError(f"the policy process died: {_death(code)}"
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
            if error.startswith("MemoryError") or "can't allocate memory" in error:
                error += f" (the policy process may use at most {self.limits.memory_gb:g} GiB)"
            raise SubmissionError(f"raised {error}", where, policy_traceback=str(reply.get("traceback")))
        return reply


def _stop(process, conn) -> None:
    """End a policy process: ask, then terminate, then kill."""
    if process.is_alive():
        try:
            conn.send_bytes(wire.encode({"cmd": "close"}))
        except OSError:
            pass
        process.join(2)
    if process.is_alive():
        process.terminate()
        process.join(2)
    if process.is_alive():
        process.kill()
        process.join(2)
    conn.close()
