"""What the command lines share: their console scripts, the name they are called by, and an error the user can fix as
one line on stderr with exit status `ERROR_EXIT`, not a traceback."""
import os
import sys
from collections.abc import Callable

ERROR_EXIT = 2
"""Exit status of a command stopped by an error it names (bad input, a missing or malformed file)."""

SCRIPTS: dict[str, str] = {
    "ota-demos": "ota_skill.demos",
    "ota-train": "ota_skill.train",
    "ota-evaluate": "ota_skill.evaluate",
    "ota-bench": "ota_skill.bench",
    "ota-leaderboard": "ota_skill.leaderboard",
    "ota-submissions": "ota_skill.submissions",
    "ota-vor": "ota_skill.vor",
    "ota-gpu-check": "ota_skill.gpu_check",
}
"""Console script -> the module ``python3 -m`` runs for it (`pyproject.toml`'s ``[project.scripts]`` name the same
`main` functions)."""


def prog(module: str) -> str:
    """The name a command's usage line shows: its console script where it was started as one (``ota-bench``), else
    ``python3 -m <module>``."""
    script = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else ""
    return script if SCRIPTS.get(script) == module else f"python3 -m {module}"


def run_command(prog: str, errors: type[Exception] | tuple[type[Exception], ...], command: Callable[[], int]) -> int:
    """`command()`'s exit status; where it raises one of `errors`, `prog: <error>` on stderr and `ERROR_EXIT`."""
    try:
        return command()
    except errors as err:
        print(f"{prog}: {err}", file=sys.stderr)
        return ERROR_EXIT
