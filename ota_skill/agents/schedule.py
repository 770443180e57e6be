"""Learning-rate schedules: the factor on a layer's learning rate at an update (`lr_factor`).

`constant` is the released setting (Adam at a fixed rate for all 40,000 updates). `cosine` warms up linearly over the
first `warmup` updates and then decays along half a cosine to 0 at the last update, as PerAct and RVT train; it
depends on the update count only, so a resumed run continues on the same curve.
"""

from __future__ import annotations

import math

LR_SCHEDULES = ("constant", "cosine")
"""Schedule names of `MethodConfig.lr_schedule`."""


def lr_factor(schedule: str, step: int, updates: int, warmup: int = 0) -> float:
    """The multiplier (0..1] on the learning rate at update `step` (0-based) of `updates`."""
    if schedule == "constant":
        return 1.0
    if schedule != "cosine":
        raise ValueError(f"unknown learning-rate schedule {schedule!r}: use one of {LR_SCHEDULES}")
    if step < warmup:
        return (step + 1) / warmup
    progress = (step - warmup) / max(updates - warmup, 1)
    return max(0.5 * (1.0 + math.cos(math.pi * min(progress, 1.0))), 1e-3)
