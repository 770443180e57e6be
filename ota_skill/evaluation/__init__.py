"""Evaluation: the protocol run on a policy and what it records (paper Sec. V-VI).

- `evaluator`: a policy's evaluation episodes on the fixed seeds (`ota_skill.protocol`), as `EpisodeRecord`s;
- `metrics`: the paper's metrics (and what looking cost) over a seed's records;
- `intervals`: bootstrap confidence intervals of the leaderboard's cells;
- `episodes`: per-episode records on disk (JSONL);
- `videos`: one video per evaluation episode; `recording`: ManiSkill's `RecordEpisode` on these envs;
- `visibility`: how much of its target an act step's view showed.

Importing the package loads none of them, so the leaderboard reads the metrics and records without the simulator.
"""
