"""PolicyProcess: the worker (``python -m ota_skill.submissions.worker``) started in its sandbox, or without one.

The worker gets one end of a socket pair (a `multiprocessing.connection.Connection`), the allow-listed
environment of `sandbox.environment` and nothing else: its spec (paths, limits, the uid to become) is the
first message on the connection. Without a sandbox (`sandbox.unavailable`) it runs as the evaluator's user in a
session of its own, with a scratch folder that is removed when it stops, as is every process of that session.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
from multiprocessing.connection import Connection
from pathlib import Path

from ota_skill.submissions import sandbox, wire

SIGNAL_EXIT = 128
"""bwrap reports a process killed by signal n as exit code 128 + n."""


class PolicyProcess:
    """A running worker and the evaluator's end of its connection."""

    def __init__(self, spec: dict, folder: Path, scratch_bytes: int, sandboxed: bool):
        self.sandboxed = sandboxed
        ours, theirs = socket.socketpair()
        command = [sys.executable, "-m", "ota_skill.submissions.worker", str(theirs.fileno())]
        if sandboxed:
            uid = sandbox.sandbox_uid()
            self._scratch = None
            command = sandbox.argv(command, folder, scratch_bytes, uid)
            home = sandbox.SCRATCH
        else:
            uid = None
            self._scratch = tempfile.mkdtemp(prefix="ota-submission-")
            home = self._scratch
        try:
            self._popen = subprocess.Popen(command, pass_fds=[theirs.fileno()], stdin=subprocess.DEVNULL,
                                           env=sandbox.environment(home), cwd=home if not sandboxed else None,
                                           start_new_session=not sandboxed)
        finally:
            theirs.close()
        self.conn = Connection(ours.detach())
        self.conn.send_bytes(wire.encode({**spec, "uid": uid, "sandboxed": sandboxed}))

    def is_alive(self) -> bool:
        """Whether the worker runs."""
        return self._popen.poll() is None

    @property
    def exitcode(self) -> int | None:
        """How the worker ended, as `multiprocessing.Process.exitcode` has it (-n: killed by signal n); None while
        it runs."""
        code = self._popen.poll()
        if self.sandboxed and code is not None and code > SIGNAL_EXIT and code - SIGNAL_EXIT in signal.valid_signals():
            return -(code - SIGNAL_EXIT)
        return code

    def join(self, timeout: float) -> None:
        """Wait at most `timeout` s for the worker to end."""
        try:
            self._popen.wait(timeout)
        except subprocess.TimeoutExpired:
            pass

    def stop(self) -> None:
        """End the worker (ask, then terminate, then kill), every process it started, and its scratch folder."""
        if self.is_alive():
            try:
                self.conn.send_bytes(wire.encode({"cmd": "close"}))
            except OSError:
                pass
            self.join(2)
        for sig in (signal.SIGTERM, signal.SIGKILL):
            if self.is_alive():
                self._popen.send_signal(sig)
                self.join(2)
        if not self.sandboxed:  # in a sandbox its PID namespace ends with it; here its session is ended by hand
            try:
                os.killpg(self._popen.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            shutil.rmtree(self._scratch, ignore_errors=True)
        self.conn.close()
