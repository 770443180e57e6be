"""The policy process: imports a submission's code, builds its policy and answers the evaluator's calls.

Started by `process.PolicyProcess` as ``python -m ota_skill.submissions.worker FD`` (a fresh interpreter, in
its sandbox where one can be made), it reads its spec from the connection on file descriptor FD, confines
itself (`confine`: the uid of its sandbox, then the rlimits of its spec) before any submission code runs,
reads the weights (safetensors bytes the evaluator sends: the file need not be readable here), imports the
entry point with unpickling refused and then serves requests over the connection in `wire`'s format: ``build``
(task), ``reset``, ``observe`` and ``act`` (an observation already cut to what the policy may see), ``close``.
Every reply is ``{"ok": true, "value": ...}`` or ``{"ok": false, "error": ..., "traceback": ...}``; the
process itself never decides what is valid.

A privileged policy is bound to a replica of the task's environment in this process (built with
``obs_mode="state"``): on ``reset`` the replica is reset with the evaluator's episode seed, and before
every call it is set to the evaluator's simulator state (``get_state_dict``), so ``bind(env)`` reads
the same scene as the evaluator's without touching it.
"""

from __future__ import annotations

import importlib.util
import math
import os
import resource
import sys
import traceback
from multiprocessing.connection import Connection

import numpy as np
import torch

from ota_skill.submissions import wire
from ota_skill.submissions.guard import load_weights, no_unpickling


def _tensors(x):
    """Numpy arrays of a decoded message as torch tensors, nested."""
    if isinstance(x, dict):
        return {k: _tensors(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_tensors(v) for v in x]
    return torch.from_numpy(x) if isinstance(x, np.ndarray) else x


def _reply_value(value) -> dict:
    """A policy's return value as a reply: an array, or just its type name when it is none."""
    if torch.is_tensor(value) or isinstance(value, np.ndarray):
        try:
            wire.encode(value)
        except wire.WireError as e:
            return {"ok": True, "value": None, "type": f"tensor ({e})"}
        return {"ok": True, "value": value, "type": "array"}
    return {"ok": True, "value": None, "type": type(value).__name__}


class Server:
    """The policy process's state: the imported class, its weights, the built policy, the replica env."""

    def __init__(self, spec: dict):
        self.spec, self.policy, self.replica, self.replica_task = spec, None, None, None
        self.weights = load_weights(spec["weights"], spec["weights_bytes"].tobytes())
        with no_unpickling():
            module_name, cls_name = spec["entry_point"].split(":")
            name = f"ota_submission_{spec['name']}_{module_name}"
            loader = importlib.util.spec_from_file_location(name, spec["module_file"])
            module = importlib.util.module_from_spec(loader)
            sys.modules[name] = module
            sys.path.insert(0, spec["folder"])
            loader.loader.exec_module(module)
        self.cls = getattr(module, cls_name, None)
        if self.cls is None:
            raise LookupError(f"{spec['module_file']}: no class {cls_name!r}; entry_point names module:Class")

    def build(self, task: str) -> None:
        """Build the policy for a task (and, privileged, bind it to the replica env)."""
        with no_unpickling():
            policy = self.cls(weights=dict(self.weights), task=task)
        missing = [m for m in ("reset", "observe", "act") if not callable(getattr(policy, m, None))]
        if missing:
            raise TypeError(f"{self.spec['entry_point']}: the policy has no {', '.join(m + '()' for m in missing)}")
        if self.spec["privileged"]:
            if self.replica_task != task:
                from ota_skill import tasks
                if self.replica is not None:
                    self.replica.close()
                self.replica = tasks.make(task, camera_set=self.spec["camera_set"], obs_mode="state",
                                          render_backend="cpu")
                self.replica_task = task
            policy.bind(self.replica)
        self.policy = policy

    def sync(self, sync: dict | None, seed: int | None = None) -> None:
        """Set the replica env to the evaluator's state (after a reset with its seed, when given)."""
        if self.replica is None or sync is None:
            return
        if seed is not None:
            self.replica.reset(seed=seed)
        self.replica.unwrapped.set_state_dict(_tensors(sync))

    def handle(self, request: dict) -> dict:
        """Answer one request."""
        cmd = request["cmd"]
        if cmd == "build":
            self.build(request["task"])
            return {"ok": True, "value": None}
        if self.policy is None:
            raise RuntimeError(f"{cmd} before build")
        if cmd == "reset":
            self.sync(request.get("state"), request.get("seed"))
            self.policy.reset()
            return {"ok": True, "value": None}
        if cmd in ("observe", "act"):
            self.sync(request.get("state"))
            return _reply_value(getattr(self.policy, cmd)(_tensors(request["obs"])))
        raise ValueError(f"unknown request {cmd!r}")


def _error(e: BaseException) -> dict:
    """An exception as a reply, with its traceback."""
    return {"ok": False, "error": f"{type(e).__name__}: {e}", "traceback": traceback.format_exc()}


RLIMITS = {"memory_bytes": resource.RLIMIT_AS, "cpu_seconds": resource.RLIMIT_CPU, "files": resource.RLIMIT_NOFILE,
           "file_bytes": resource.RLIMIT_FSIZE, "processes": resource.RLIMIT_NPROC}
"""Spec field -> the rlimit it sets, soft and hard alike (the submission cannot raise it again), except that the CPU
limit's hard one is a second later: SIGXCPU names the cause first, SIGKILL follows if it is ignored."""


def cpu_used() -> int:
    """CPU seconds this process has used so far (user and system), rounded up."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return math.ceil(usage.ru_utime + usage.ru_stime)


def confine(spec: dict) -> None:
    """Become the sandbox's uid (started by root: every capability goes with it), then set the spec's rlimits.

    The CPU limit counts from here: the worker's own start (importing torch) is not the submission's. Without a
    sandbox the process limit is left alone: it would count every process of the evaluator's user.
    """
    if spec.get("uid") is not None:
        os.setgroups([])
        os.setresgid(spec["uid"], spec["uid"], spec["uid"])
        os.setresuid(spec["uid"], spec["uid"], spec["uid"])
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    values = {**spec, "cpu_seconds": spec.get("cpu_seconds") and cpu_used() + spec["cpu_seconds"]}
    for field, limit in RLIMITS.items():
        if values.get(field) and (spec["sandboxed"] or limit != resource.RLIMIT_NPROC):
            resource.setrlimit(limit, (values[field], values[field] + (limit == resource.RLIMIT_CPU)))


def serve(conn, spec: dict) -> None:
    """The policy process's main loop, confined."""
    confine(spec)
    torch.set_num_threads(1)
    try:
        server = Server(spec)
        conn.send_bytes(wire.encode({"ok": True, "value": None}))
    except BaseException as e:  # the submission's import failed: say so, then stop
        conn.send_bytes(wire.encode(_error(e)))
        return
    while True:
        try:
            request = wire.decode(conn.recv_bytes())
        except EOFError:
            return
        if request.get("cmd") == "close":
            return
        try:
            reply = server.handle(request)
        except BaseException as e:  # the policy's own exception goes back with its traceback
            reply = _error(e)
        conn.send_bytes(wire.encode(reply))


def main() -> None:
    """``python -m ota_skill.submissions.worker FD``: read the spec from the connection on FD, then serve."""
    conn = Connection(int(sys.argv[1]))
    serve(conn, wire.decode(conn.recv_bytes()))


if __name__ == "__main__":
    main()
