"""What happened at each demo waypoint: every act step of a closed loop against the demo keyframe it was at
(`evaluation.waypoints`)."""

from __future__ import annotations

import pytest
import torch

from ota_skill.evaluation.evaluator import run_episodes
from ota_skill.evaluation.waypoints import scene_keyframes, step_table, waypoint_table

TASK = "press_switch"
SEEDS = [0, 1]


class DemoReplay:
    """Sends the scene's own demo keyframes in order (keyframe `repeat` twice): a closed loop whose breakdown is
    known."""

    camera_set = "active"

    def __init__(self, env, repeat: int | None = None):
        self.base, self.repeat = env.unwrapped, repeat

    def reset(self) -> None:
        keyframes = self.base.demo_keyframes()
        if self.repeat is not None:
            keyframes.insert(self.repeat, keyframes[self.repeat])
        self.plan, self.step = keyframes, 0

    def observe(self, obs: dict) -> torch.Tensor:
        return self.plan[min(self.step, len(self.plan) - 1)].view

    def act(self, obs: dict) -> torch.Tensor:
        kf = self.plan[min(self.step, len(self.plan) - 1)]
        self.step += 1
        return torch.cat([kf.pose, kf.gripper_open[:, None]], -1)


@pytest.fixture(scope="module")
def env(make_env):
    return make_env(TASK, render_backend="cpu")


def test_the_replayed_demo_is_at_each_keyframe_and_passes_it(env):
    records = run_episodes(env, DemoReplay(env), SEEDS)
    keyframes = scene_keyframes(env, SEEDS)
    steps = step_table(records, keyframes)
    assert all(r.success for r in records) and len(steps) == sum(len(k) for k in keyframes.values())
    assert steps.passed.all() and steps.gripper_right.all() and not steps.invalid.any()
    assert steps.position_cm.max() < 1e-3 and steps.rotation_deg.max() < 0.1 and steps.view_deg.max() < 0.1
    table = waypoint_table(steps, keyframes)
    assert list(table.index) == [k.name for k in keyframes[SEEDS[0]]]
    assert (table.episodes_at == len(SEEDS)).all() and (table.episodes_passed == len(SEEDS)).all()


def test_a_repeated_keyframe_is_scored_against_the_waypoint_the_episode_was_at(env):
    records = run_episodes(env, DemoReplay(env, repeat=0), SEEDS[:1])
    keyframes = scene_keyframes(env, SEEDS[:1])
    steps = step_table(records, keyframes)
    first, second = keyframes[SEEDS[0]][:2]
    again = steps.iloc[1]  # the first keyframe sent again while the episode is at the second waypoint
    assert steps.iloc[0].passed and again.waypoint == second.name and not again.passed
    assert again.position_cm == pytest.approx(100 * float((first.pose[0, :3] - second.pose[0, :3]).norm()), abs=1e-3)
    table = waypoint_table(steps, keyframes)
    assert table.loc[second.name, "steps"] == 2 and table.loc[second.name, "passed"] == 0.5
