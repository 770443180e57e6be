"""What a policy process sees: a bubblewrap sandbox (`argv`) and an allow-listed environment (`environment`).

Inside the sandbox (`bwrap`, the sandbox Flatpak uses) the process has its own network namespace (no
network: loopback only), its own PID, IPC and UTS namespaces, a new session, and dies with the evaluator. Its
file system is a read-only view of `/usr`, a few files of `/etc` (`ETC`), the Python installation (`python_dirs`:
the prefixes and site-packages, and the `ota_skill` package alone, not the checkout around it) and the
submission's own folder; the repository, its results, runs, demo caches and the other submissions are not
there. It writes only to `SCRATCH`, a size-capped tmpfs that is its home and working directory and is gone
when the process ends. Started by root, the process first becomes `uid` (an unused uid of its own: no
capabilities, and the process limit counts its own processes only; `worker.confine`).

`unavailable()` says why no sandbox can be made here (bwrap missing, or the kernel refusing namespaces);
`remote.RemotePolicy` then warns and runs the policy without one, or refuses a hidden-seed evaluation.
"""

from __future__ import annotations

import functools
import os
import secrets
import shutil
import subprocess
import sys
from pathlib import Path

import ota_skill

SCRATCH = "/tmp"
"""The policy process's home, working and temporary directory inside the sandbox: its only writable place."""
ETC = ("/etc/ld.so.cache", "/etc/ld.so.conf", "/etc/ld.so.conf.d", "/etc/alternatives", "/etc/localtime",
       "/etc/nsswitch.conf", "/etc/passwd", "/etc/group", "/etc/vulkan", "/etc/fonts")
"""What of /etc the sandbox shows: the dynamic linker's cache, library alternatives, time zone, user names, Vulkan,
fontconfig's configuration (matplotlib's font manager reads it)."""
MERGED = ("/bin", "/sbin", "/lib", "/lib32", "/lib64", "/libx32")
"""Top-level folders that are links into /usr on a merged-/usr system (else shown read-only as they are)."""
THREADS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS")
"""Thread-count variables set to 1 in the policy process (torch is set to one thread as well)."""
UIDS = (1 << 20, 1 << 30)
"""Range of the uid a sandbox started by root runs as (drawn at random: one unused by anyone else)."""


def environment(home: str) -> dict[str, str]:
    """The policy process's whole environment (an allow-list): PATH, home, locale, thread counts; nothing of the
    evaluator's (no salt, no token)."""
    env = {"PATH": os.pathsep.join([str(Path(sys.executable).parent), "/usr/local/bin", "/usr/bin", "/bin"]),
           "HOME": home, "TMPDIR": home, "USER": "submission", "LOGNAME": "submission",
           "LANG": "C.UTF-8", "LC_ALL": "C.UTF-8", "PYTHONPATH": str(package_dir().parent),
           "PYTHONDONTWRITEBYTECODE": "1", "PYTHONUNBUFFERED": "1"}
    return env | dict.fromkeys(THREADS, "1")


def package_dir() -> Path:
    """The `ota_skill` package folder (the worker's code; in a checkout, the checkout's other files stay hidden)."""
    return Path(ota_skill.__file__).resolve().parent


def python_dirs() -> list[Path]:
    """Folders of the Python installation the policy process needs: prefixes, site-packages, `ota_skill`."""
    import site
    dirs = {sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix, *site.getsitepackages()}
    if site.ENABLE_USER_SITE and os.path.isdir(site.getusersitepackages()):
        dirs.add(site.getusersitepackages())
    dirs.add(str(Path(sys.executable).resolve().parent))
    return _outermost([Path(d).resolve() for d in dirs if os.path.isdir(d)] + [package_dir()])


def _outermost(paths: list[Path]) -> list[Path]:
    """The paths not inside another one of them (nor inside /usr, shown whole), sorted."""
    shown = [Path("/usr")]
    for path in sorted(set(paths), key=lambda p: len(p.parts)):
        if not any(path == s or s in path.parents for s in shown):
            shown.append(path)
    return sorted(shown[1:])


def argv(command: list[str], folder: Path, scratch_bytes: int, uid: int | None) -> list[str]:
    """The bwrap command line that runs `command` in the sandbox, `folder` (the submission) shown read-only.

    `uid`, when the evaluator is root: the sandbox keeps the two capabilities the worker needs to become it.
    """
    args = [_bwrap(), "--unshare-net", "--unshare-pid", "--unshare-ipc", "--unshare-uts", "--unshare-cgroup-try",
            "--die-with-parent", "--new-session", "--ro-bind", "/usr", "/usr"]
    for top in MERGED:
        if os.path.islink(top):
            args += ["--symlink", os.readlink(top), top]
        elif os.path.isdir(top):
            args += ["--ro-bind", top, top]
    args += ["--perms", "0755", "--dir", "/etc"]  # (a missing parent would be 0700: see below)
    for path in ETC:
        args += ["--ro-bind-try", path, path]
    args += ["--proc", "/proc", "--dev", "/dev", "--remount-ro", "/dev",  # its devices, but no unbounded /dev/shm
             "--perms", "1777", "--size", str(scratch_bytes), "--tmpfs", SCRATCH]
    shown = [*python_dirs(), folder.resolve()]
    made = {Path("/"), Path(SCRATCH)}
    for path in shown:  # bwrap would make a bind's missing parents 0700: make them 0755, so any uid passes through
        for parent in reversed(path.parents):
            if parent not in made:
                made.add(parent)
                args += ["--perms", "0755", "--dir", str(parent)]
    for path in shown:
        args += ["--ro-bind", str(path), str(path)]
    args += ["--remount-ro", "/", "--chdir", SCRATCH]
    if uid is not None:
        args += ["--cap-add", "CAP_SETUID", "--cap-add", "CAP_SETGID"]
    return [*args, "--", *command]


def sandbox_uid() -> int | None:
    """The uid a sandbox's process becomes: a fresh one when the evaluator is root, else None (it stays the user)."""
    return secrets.randbelow(UIDS[1] - UIDS[0]) + UIDS[0] if os.geteuid() == 0 else None


def _bwrap() -> str:
    """The bwrap executable; FileNotFoundError when it is not installed."""
    path = shutil.which("bwrap")
    if path is None:
        raise FileNotFoundError("bwrap (bubblewrap) is not installed: apt-get install bubblewrap")
    return path


@functools.cache
def unavailable() -> str | None:
    """Why no sandbox can be made on this machine (None when one can): tried once, with the real command line."""
    try:
        probe = argv([sys.executable, "-c", ""], package_dir(), 1 << 20, sandbox_uid())
        done = subprocess.run(probe, capture_output=True, text=True, timeout=60, env=environment(SCRATCH))
    except (FileNotFoundError, subprocess.TimeoutExpired) as e:
        return str(e)
    if done.returncode != 0:
        return f"bwrap cannot make a sandbox here ({done.stderr.strip() or f'exit code {done.returncode}'})"
    return None
