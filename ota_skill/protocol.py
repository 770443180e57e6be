"""The benchmark protocol's fixed terms (paper Sec. V), which the envs, the evaluator, the metrics, the leaderboard
and the submission checks share; nothing here imports more than the standard library.

An episode has at most `MAX_STEPS` observe+act steps. Evaluation seeds are disjoint from the demo seeds (0..) and
fixed per seed index, so every method sees the same scenes: episode e of seed index s uses env seed
``EVAL_SEED_BASE + 1000 * s + e`` (`eval_seeds`).
"""

MAX_STEPS = 10
"""Act steps per episode (paper Sec. V: episodes are limited to 10 steps)."""
EVAL_SEED_BASE = 10_000
"""First evaluation seed; demos use seeds from 0, far below."""


def eval_seeds(seed_index: int, episodes: int) -> list[int]:
    """Environment seeds of one seed index's evaluation episodes."""
    if seed_index < 0 or episodes < 1:
        raise ValueError(f"seed_index must be >= 0 and episodes >= 1, got {seed_index}, {episodes}")
    return [EVAL_SEED_BASE + 1000 * seed_index + e for e in range(episodes)]
