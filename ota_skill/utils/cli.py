"""What the `python -m ota_skill.<command>` entry points share: an error the user can fix is one line on
stderr and exit status `ERROR_EXIT`, not a traceback."""
import sys
from collections.abc import Callable

ERROR_EXIT = 2
"""Exit status of a command stopped by an error it names (bad input, a missing or malformed file)."""


def run_command(prog: str, errors: type[Exception] | tuple[type[Exception], ...], command: Callable[[], int]) -> int:
    """`command()`'s exit status; where it raises one of `errors`, `prog: <error>` on stderr and `ERROR_EXIT`."""
    try:
        return command()
    except errors as err:
        print(f"{prog}: {err}", file=sys.stderr)
        return ERROR_EXIT
