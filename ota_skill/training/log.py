"""A training run's metrics log: ``metrics.jsonl`` in the run directory and, when asked, a wandb run."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from ota_skill.utils.files import atomic_write_text


class MetricsLog:
    """Appends metrics rows to `metrics.jsonl` (and wandb when enabled); only this class writes logs."""

    def __init__(self, run_dir: Path, keep_until: int | None, wandb_run=None):
        self.path, self.wandb = run_dir / "metrics.jsonl", wandb_run
        if keep_until is not None and self.path.exists():
            rows = [r for r in (json.loads(x) for x in self.path.read_text().splitlines() if x.strip())
                    if r.get("update", 0) <= keep_until]
            atomic_write_text(self.path, "".join(json.dumps(r) + "\n" for r in rows))
        elif keep_until is None and self.path.exists():
            self.path.unlink()
        self.file = open(self.path, "a")

    def write(self, row: dict) -> None:
        """Append one row (NaN written as null)."""
        row = {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
        self.file.write(json.dumps(row) + "\n")
        self.file.flush()
        if self.wandb is not None:
            self.wandb.log({k: v for k, v in row.items() if k != "update" and v is not None}, step=row["update"])

    def close(self) -> None:
        """Close the file and finish the wandb run."""
        self.file.close()
        if self.wandb is not None:
            self.wandb.finish()


def wandb_run(run_dir: Path, name: str, config: dict):
    """A wandb run: online when logged in, else offline; `WANDB_MODE` (e.g. disabled) wins."""
    import wandb

    logged_in = bool(os.environ.get("WANDB_API_KEY")) or "api.wandb.ai" in (
        (Path.home() / ".netrc").read_text() if (Path.home() / ".netrc").exists() else "")
    mode = os.environ.get("WANDB_MODE") or ("online" if logged_in else "offline")
    return wandb.init(project="ota-skill", name=name, id=name.replace("/", "_"), dir=str(run_dir), config=config,
                      mode=mode, resume="allow")
