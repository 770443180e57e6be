"""Packages whose public names load on first use, so that a command's ``--help`` (which imports the package of its
``__main__``) answers without loading the simulator, torch or pandas."""
import importlib
import sys
from collections.abc import Callable


def lazy_names(package: str, names: dict[str, str]) -> Callable[[str], object]:
    """A module ``__getattr__`` (PEP 562) for `package` that imports each of `names` (public name -> the module that
    defines it, absolute or relative to `package`) when it is first asked for, and keeps it in the package."""

    def __getattr__(name: str) -> object:
        if name not in names:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(names[name], package), name)
        setattr(sys.modules[package], name, value)
        return value

    return __getattr__
