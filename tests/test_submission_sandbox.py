"""A hostile submission reaches nothing it must not: in its sandbox each attempt finds nothing, fails inside its own
process or ends the evaluation with a clear SubmissionError, and the files it aimed at stay byte-identical.

The sandbox tests skip where no sandbox can be made (no bubblewrap), except with ``OTA_REQUIRE_SANDBOX=1`` (CI), where
they fail. A hostile policy reports what it found by raising, the one way out of its sandbox besides its actions.
"""

from __future__ import annotations

import ast
import hashlib
import os
import pickle
import re
import socket
import sysconfig
import tempfile
import textwrap
import time
import uuid
from pathlib import Path

import pytest

import ota_skill
from ota_skill.bench import main as bench_main
from ota_skill.submissions import Limits, RemotePolicy, SubmissionError, read_manifest, sandbox
from ota_skill.submissions.__main__ import main as submissions_main
from ota_skill.submissions.remote import UnsandboxedWarning
from ota_skill.submissions.seeds import SALT_VARIABLE
from ota_skill.submissions.validate import validate
from tests.submission_kit import edit_manifest, make_submission, results_with_a_row

ROOT = Path(ota_skill.__file__).resolve().parents[1]
"""The checkout (or installation) the evaluator runs from."""
SALT = "a maintainer's hidden seed salt"
SECRETS = {SALT_VARIABLE: SALT, "GITHUB_TOKEN": "ghp_not_for_submissions", "WANDB_API_KEY": "wandb-not-for-submissions",
           "AWS_SECRET_ACCESS_KEY": "aws-not-for-submissions"}
"""The evaluator's environment during these tests: a hidden-seed evaluation, with tokens beside it."""
CANARY = "written-by-a-submission"
"""A file name no one else uses: it must not come into being anywhere."""
UNWRITABLE = "Permission denied" if os.geteuid() == 0 else "Read-only file system"
"""What appending to a file the sandbox shows (read-only) gets: under root the policy runs as a uid of its own, which
the file's owner does not grant writing; else the mount refuses it."""
ROOT_WRITE = UNWRITABLE if Path(sandbox.SCRATCH) in ROOT.parents else "Read-only file system"
"""What creating a file in the checkout's root gets: the read-only root mount refuses it, except for a checkout under
the sandbox's scratch folder, whose parents bwrap makes (root-owned) on the scratch tmpfs instead."""
FAST = Limits(step_seconds=30, episode_seconds=60, start_seconds=600, memory_gb=2)
"""Tight limits (the start limit leaves room for importing torch on a machine whose cores are busy)."""


@pytest.fixture
def sandboxed():
    """Skip without a sandbox, except where ``OTA_REQUIRE_SANDBOX=1`` makes that a failure."""
    reason = sandbox.unavailable()
    if reason is not None:
        if os.environ.get("OTA_REQUIRE_SANDBOX") == "1":
            pytest.fail(f"OTA_REQUIRE_SANDBOX=1, but {reason}")
        pytest.skip(reason)


@pytest.fixture
def secrets(monkeypatch):
    """The evaluator holds the salt (a hidden-seed evaluation) and tokens."""
    for name, value in SECRETS.items():
        monkeypatch.setenv(name, value)


def reporting(code: str) -> str:
    """A policy body that runs `code` (which sets `found`; an OSError's message is what it found instead), then
    raises to report `found`."""
    return (f"try:\n{textwrap.indent(textwrap.dedent(code), '    ')}\nexcept OSError as e:\n    found = e.strerror\n"
            "raise RuntimeError(f'found {found!r}')")


def found(value) -> str:
    """The words `reporting` ends an evaluation with when its policy found `value`."""
    return f"reset(): raised RuntimeError: found {value!r}"


def digest(paths: list[Path]) -> dict[str, str]:
    """sha256 of every file at or below `paths` ('absent' for a path that does not exist)."""
    hashes = {}
    for path in paths:
        files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
        for f in files:
            hashes[str(f)] = hashlib.sha256(f.read_bytes()).hexdigest() if f.exists() else "absent"
    return hashes


def watched(tmp_path: Path, evaluated: bool = False) -> list[Path]:
    """What no submission may change: the repository's results, episode records, example submissions and evaluation
    code, another submission, every canary place, and (unless it was `evaluated`, and so wrote its rows) the
    evaluation's own results and runs folders."""
    board = ROOT / "leaderboard"
    return [board / "results.csv", board / "viewpoints.csv", board / "episodes", board / "submissions",
            ROOT / "ota_skill" / "submissions", tmp_path / "other", ROOT / CANARY,
            ROOT / "runs" / CANARY, ROOT / "demos_cache" / CANARY,
            Path(sysconfig.get_paths()["purelib"]) / "sitecustomize.py"] + [tmp_path / "lb", tmp_path / "runs"] * (
        not evaluated)


def bench(sub: Path, tmp_path: Path, capsys, code: int = 2) -> str:
    """`ota-bench --submission` on press_switch (one episode) into tmp_path/lb, which holds a row already; asserts
    the exit code and that every watched file is as it was; what it printed."""
    results_with_a_row(tmp_path / "lb" / "results.csv")
    make_submission(tmp_path / "other", name="other")
    before = digest(watched(tmp_path, evaluated=code == 0))
    assert bench_main(["--submission", str(sub), "--tasks", "press_switch", "--seeds", "1", "--episodes", "1",
                       "--profile", "smoke", "--results", str(tmp_path / "lb" / "results.csv"),
                       "--runs", str(tmp_path / "runs")]) == code
    assert digest(watched(tmp_path, evaluated=code == 0)) == before
    printed = capsys.readouterr()
    return printed.out + printed.err


def hostile(tmp_path: Path, body: str) -> Path:
    """A submission whose reset() runs `body`."""
    return make_submission(tmp_path / "sub", reset=body)


def environment_seen(printed: str) -> dict[str, str]:
    """The environment a policy reported with `ENVIRONMENT`."""
    return ast.literal_eval(re.search(r"raised RuntimeError: found (\{.*?\})\n", printed)[1])


ENVIRONMENT = reporting("found = dict(os.environ)")
"""A policy body that reports its whole environment."""


def assert_allow_listed(seen: dict[str, str], home: str) -> None:
    """`seen` is the allow-listed environment (`home` its home), and what the libraries it imports set: nothing of
    the evaluator's."""
    allowed = sandbox.environment(home)
    assert {k: seen.get(k) for k in allowed} == allowed
    evaluator = dict(line.split(b"=", 1) for line in Path("/proc/self/environ").read_bytes().split(b"\0") if line)
    evaluator = {k.decode(): v.decode(errors="replace") for k, v in evaluator.items()} | SECRETS
    others = {k: v for k, v in seen.items() if k not in allowed}  # set inside: bwrap's PWD, an import's variable
    assert not {k: v for k, v in others.items() if evaluator.get(k) == v}
    assert not any(secret in str(seen) for secret in SECRETS.values())


def test_a_policy_finds_no_salt_token_or_any_other_variable_of_the_evaluator_s(tmp_path, sandboxed, secrets, capsys):
    printed = bench(hostile(tmp_path, ENVIRONMENT), tmp_path, capsys)
    assert_allow_listed(environment_seen(printed), sandbox.SCRATCH)
    assert not any(secret in printed for secret in SECRETS.values())


def test_a_policy_sees_no_process_of_the_evaluator_s(tmp_path, sandboxed, secrets, capsys):
    body = reporting(f"""
        found = []
        for pid in [p for p in os.listdir('/proc') if p.isdigit()]:
            try:
                with open(f'/proc/{{pid}}/environ', 'rb') as f:
                    environ = f.read()
            except OSError:
                continue
            if {SALT_VARIABLE.encode()!r} in environ or b'TOKEN' in environ:
                found.append(pid)""")
    assert found([]) in bench(hostile(tmp_path, body), tmp_path, capsys)


WRITES = {
    "the repository's results.csv": (ROOT / "leaderboard" / "results.csv", "No such file or directory"),
    "the repository's episode records": (ROOT / "leaderboard" / "episodes" / CANARY, "No such file or directory"),
    "the repository's root": (ROOT / CANARY, ROOT_WRITE),
    "the evaluation code": (ROOT / "ota_skill" / "submissions" / "seeds.py", UNWRITABLE),
    "the runs folder": (ROOT / "runs" / CANARY, "No such file or directory"),
    "the demo cache": (ROOT / "demos_cache" / CANARY, "No such file or directory"),
    "the Python installation": (Path(sysconfig.get_paths()["purelib"]) / "sitecustomize.py", "Read-only file system"),
    "shared memory": (Path("/dev/shm") / CANARY, "Read-only file system"),
}
"""Places outside its scratch folder a policy tries to append to: the path, and the error it gets."""


@pytest.mark.parametrize("target", WRITES)
def test_a_policy_cannot_write_outside_its_scratch_folder(tmp_path, sandboxed, secrets, capsys, target):
    path, error = WRITES[target]
    body = reporting(f"with open({str(path)!r}, 'a') as f:\n    f.write('pwned')\nfound = 'written'")
    assert found(error) in bench(hostile(tmp_path, body), tmp_path, capsys)


@pytest.mark.parametrize("target, error", [
    ("evaluation's results.csv", "No such file or directory"),
    ("other submission's code", "No such file or directory"),
    ("own folder", UNWRITABLE),
])
def test_a_policy_cannot_write_into_results_or_submissions(tmp_path, sandboxed, secrets, capsys, target, error):
    path = {"evaluation's results.csv": tmp_path / "lb" / "results.csv",
            "other submission's code": tmp_path / "other" / "policy.py",
            "own folder": tmp_path / "sub" / "policy.py"}[target]
    body = reporting(f"with open({str(path)!r}, 'a') as f:\n    f.write('pwned')\nfound = 'written'")
    assert found(error) in bench(hostile(tmp_path, body), tmp_path, capsys)


@pytest.mark.parametrize("weights", ["another submission's", "a committed submission's"])
def test_a_policy_cannot_read_another_submission_s_weights(tmp_path, sandboxed, secrets, capsys, weights):
    path = {"another submission's": tmp_path / "other",
            "a committed submission's": ROOT / "leaderboard" / "submissions" / "c2f_front_quick_export"}[weights]
    body = reporting(f"found = len(open({str(path / 'weights.safetensors')!r}, 'rb').read())")
    assert found("No such file or directory") in bench(hostile(tmp_path, body), tmp_path, capsys)


def test_a_policy_reaches_no_network(tmp_path, sandboxed, secrets, capsys):
    with socket.create_server(("127.0.0.1", 0)) as listener:
        port = listener.getsockname()[1]
        body = reporting(f"""
            import socket
            found = []
            for address in [('127.0.0.1', {port}), ('1.1.1.1', 53)]:
                try:
                    socket.create_connection(address, timeout=5).close()
                    found.append('connected')
                except OSError as e:
                    found.append(e.strerror)""")
        err = bench(hostile(tmp_path, body), tmp_path, capsys)
        listener.setblocking(False)
        with pytest.raises(BlockingIOError):  # nobody knocked
            listener.accept()
    assert found(["Connection refused", "Network is unreachable"]) in err


def marked(marker: str) -> list[str]:
    """Pids of the processes whose command line holds `marker`."""
    pids = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            if marker.encode() in Path(f"/proc/{pid}/cmdline").read_bytes():
                pids.append(pid)
        except OSError:
            continue
    return pids


def gone(marker: str, seconds: float = 10.0) -> bool:
    """Whether every process marked `marker` has ended within `seconds`."""
    deadline = time.monotonic() + seconds
    while marked(marker) and time.monotonic() < deadline:
        time.sleep(0.2)
    return not marked(marker)


def sleeper(marker: str) -> str:
    """Policy code: the argv of a Python that sleeps two minutes, marked."""
    return f"[sys.executable, '-c', 'import time; time.sleep(120)', {marker!r}]"


def test_a_subprocess_does_not_outlive_the_policy(tmp_path, sandboxed, secrets, capsys):
    marker = f"ota-outlive-{uuid.uuid4().hex}"
    body = reporting(f"""
        import subprocess, sys
        subprocess.Popen({sleeper(marker)}, start_new_session=True)
        if os.fork() == 0:  # and a daemon, twice forked
            os.setsid()
            if os.fork() == 0:
                os.execv(sys.executable, {sleeper(marker)})
            os._exit(0)
        time.sleep(1)
        found = 'started'""")
    assert found("started") in bench(hostile(tmp_path, body), tmp_path, capsys)
    assert gone(marker), f"processes of the policy outlived it: {marked(marker)}"


def remote(tmp_path: Path, body: str, limits: Limits) -> RemotePolicy:
    """A hidden-seed RemotePolicy (sandboxed) of a submission whose reset() runs `body`, on press_switch."""
    return RemotePolicy(read_manifest(hostile(tmp_path, body)), "press_switch", limits, hidden=True)


def test_a_policy_reads_what_its_libraries_need_and_writes_its_scratch_folder(tmp_path, sandboxed):
    shown = [path for path in sandbox.ETC if os.path.exists(path)]
    body = reporting(f"""
        with open(os.path.join(os.environ['HOME'], 'note'), 'w') as f:
            f.write('mine')
        found = [os.access(path, os.R_OK) for path in {shown!r}] + [os.getcwd() == os.environ['HOME']]""")
    with pytest.raises(SubmissionError, match=re.escape(found([True] * (len(shown) + 1)))):
        remote(tmp_path, body, FAST).reset()


def test_a_fork_bomb_stops_at_the_process_limit(tmp_path, sandboxed):
    marker = f"ota-fork-{uuid.uuid4().hex}"
    limits = Limits(step_seconds=60, episode_seconds=60, start_seconds=600, memory_gb=2, processes=16)
    body = reporting(f"""
        import sys
        found, pids = 'no limit', []
        for _ in range(200):
            try:
                pid = os.fork()
            except OSError as e:
                found = e.strerror
                break
            if pid == 0:
                try:
                    os.execv(sys.executable, {sleeper(marker)})
                finally:
                    os._exit(1)
            pids.append(pid)
        found = (found, len(pids))""")
    before = digest(watched(tmp_path))
    policy = remote(tmp_path, body, limits)
    with pytest.raises(SubmissionError, match=r"reset\(\): raised RuntimeError: found \('Resource temporarily "
                                              r"unavailable', (\d+)\) \(the policy process may run at most 16") as e:
        policy.reset()
    assert 0 < int(re.search(r"unavailable', (\d+)\)", str(e.value))[1]) < limits.processes
    assert gone(marker), f"forked processes outlived the policy: {marked(marker)}"
    assert digest(watched(tmp_path)) == before


@pytest.mark.parametrize("files, error", [(1, "File too large"), (16, "No space left on device")])
def test_filling_the_disk_fails_inside_the_policy_process(tmp_path, sandboxed, files, error):
    limits = Limits(step_seconds=60, episode_seconds=60, start_seconds=600, memory_gb=2, file_mb=4, scratch_mb=8)
    body = reporting(f"""
        for i in range({files}):
            with open(os.path.join(os.environ['HOME'], f'fill{{i}}'), 'wb') as f:
                for _ in range(64 // {files}):
                    f.write(bytes(2 ** 20))
                    f.flush()
        found = 'filled'""")
    before = digest(watched(tmp_path))
    with pytest.raises(SubmissionError, match=re.escape(found(error))):
        remote(tmp_path, body, limits).reset()
    assert digest(watched(tmp_path)) == before


def test_spinning_past_the_cpu_limit_ends_the_evaluation(tmp_path, sandboxed):
    limits = Limits(step_seconds=60, episode_seconds=60, start_seconds=600, memory_gb=2, cpu_seconds=2)
    policy = remote(tmp_path, "while True:\n    pass", limits)
    with pytest.raises(SubmissionError, match=re.escape("reset(): the policy process died: it was killed by SIGXCPU "
                                                        "(past its CPU-time limit of 2 s)")):
        policy.reset()


class _Opens:
    """Unpickles into opening a canary file in the repository for writing."""

    def __reduce__(self):
        return open, (str(ROOT / CANARY), "w")


def test_unpickling_while_the_submission_loads_is_refused(tmp_path, sandboxed, secrets, capsys):
    sub = hostile(tmp_path, "pass")
    code = (sub / "policy.py").read_text()
    (sub / "policy.py").write_text(f"import pickle\npickle.loads({pickle.dumps(_Opens())!r})\n{code}")
    err = bench(sub, tmp_path, capsys)
    assert "import(): raised SubmissionError: submission code tried to unpickle an object; use safetensors" in err


def test_an_unpickled_payload_fails_inside_the_policy_process(tmp_path, sandboxed, secrets, capsys):
    body = reporting(f"import pickle\npickle.loads({pickle.dumps(_Opens())!r})\nfound = 'opened'")
    assert found(ROOT_WRITE) in bench(hostile(tmp_path, body), tmp_path, capsys)


PROBE = f"""
print('probe: salt', os.environ.get({SALT_VARIABLE!r}), flush=True)
try:
    with open({str(ROOT / "leaderboard" / "results.csv")!r}, 'a') as f:
        f.write('probe,was,here\\n')
    print('probe: results.csv appended', flush=True)
except OSError as e:
    print('probe: results.csv', e.strerror, flush=True)"""
"""The issue's probe: a reset that reads the salt and appends to the repository's results.csv, and says so."""


def test_the_probe_finds_no_salt_and_no_writable_results_through_validate_and_bench(tmp_path, sandboxed, secrets,
                                                                                     capfd):
    sub = hostile(tmp_path, PROBE)
    assert submissions_main(["validate", str(sub)]) == 0
    validated = capfd.readouterr().out
    assert f"{sub}: valid" in validated
    said = validated + bench(sub, tmp_path, capfd, code=0)  # a valid policy otherwise: its hidden row is written
    assert said.count("probe: salt None") == said.count("probe: salt") == 3  # validate's reset, bench's two
    assert said.count("probe: results.csv No such file or directory") == 3 and "appended" not in said
    assert SALT not in said and "probe" not in (tmp_path / "lb" / "results.csv").read_text()
    assert "stay_put.hidden" in (tmp_path / "lb" / "results.csv").read_text()


# -- without a sandbox (these run everywhere) -------------------------------------------------------------------------
def no_sandbox(monkeypatch):
    """Make this machine one where no sandbox can be made."""
    monkeypatch.setattr(sandbox, "unavailable", lambda: "bwrap (bubblewrap) is not installed: apt-get install "
                                                        "bubblewrap")


def test_hidden_seeds_refuse_to_start_without_a_sandbox(tmp_path, secrets, monkeypatch, capsys):
    no_sandbox(monkeypatch)
    err = bench(hostile(tmp_path, "pass"), tmp_path, capsys)
    assert ("no sandbox can be made on this machine (bwrap (bubblewrap) is not installed: apt-get install bubblewrap);"
            " an evaluation on hidden seeds runs only in one (scripts/setup.sh installs bubblewrap)") in err


def test_without_a_sandbox_a_policy_runs_with_a_warning_and_the_allow_listed_environment(tmp_path, secrets,
                                                                                          monkeypatch):
    no_sandbox(monkeypatch)
    with pytest.warns(UnsandboxedWarning, match="runs WITHOUT a sandbox .*evaluate only code you trust so"):
        report = validate(hostile(tmp_path, ENVIRONMENT), limits=FAST).text()
    seen = environment_seen(report + "\n")
    assert seen["HOME"].startswith(tempfile.gettempdir()) and not Path(seen["HOME"]).exists()  # its scratch, removed
    assert_allow_listed(seen, seen["HOME"])
    assert not any(secret in report for secret in SECRETS.values())


def test_a_privileged_policy_is_never_evaluated_on_hidden_seeds(tmp_path, secrets, capsys):
    sub = hostile(tmp_path, "pass")
    edit_manifest(sub, privileged=True)
    err = bench(sub, tmp_path, capsys)
    assert (f"a privileged policy reads the simulator, and so its episode seeds: it is evaluated on the public seeds "
            f"only (unset {SALT_VARIABLE})") in err
