"""Training: every method learns here (paper Sec. V).

- `trainer`: one run (`train`): seeding, demo filling, online episodes, updates, checkpoints;
- `config`: the method at a profile's scale (`resolve`) and what a run directory records (`run_config`);
- `profiles`: the scales a method trains at (`smoke`, `quick`, `paper`); light, the leaderboard reads it;
- `envs`: the env a run steps and re-renders its demos in;
- `demo_replay`: a task's demos as replay rows;
- `log`: ``metrics.jsonl`` and wandb;
- `accuracy`: how often a trained policy reproduces the demos' keyframe actions.

A run's checkpoint file and loading its greedy policy belong to the agents (`ota_skill.agents.checkpoint`,
`ota_skill.agents.stack.load_policy`), so evaluating a policy needs none of these modules.
"""
