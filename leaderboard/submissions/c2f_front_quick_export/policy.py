"""An ota-skill training run exported as a submission (`python3 -m ota_skill.submissions export`).

It rebuilds the run's greedy policy from `run.json` (the resolved method config) and the weights, as
`ota_skill.agents.stack.load_policy` does, on the CPU.
"""

import json
from pathlib import Path

from ota_skill.agents.methods import MethodConfig
from ota_skill.agents.stack import Stack, TrainedPolicy

RUN = json.loads((Path(__file__).parent / "run.json").read_text())
"""The exported run: its method config, task, method, seed, profile and updates."""


class TrainedRun(TrainedPolicy):
    """The run's greedy policy (both Q-attention layers, no learning)."""

    def __init__(self, weights: dict, task: str):
        if task != RUN["task"]:
            raise ValueError(f"this run was trained on {RUN['task']!r}, not {task!r}")
        stack = Stack(MethodConfig.from_dict(RUN["config"]))
        stack.build(training=False, device="cpu")
        stack.load_state_dict(weights)
        super().__init__(stack, {k: RUN[k] for k in ("task", "method", "seed", "profile", "updates")})
