"""OTA-MeatOnGrill-v1: the chicken starts in the table area beside the grill, and the occlusion
(once the chicken lies on the grate, overhead cannot see it; front can). Shared checks, the
chicken's spawn box included: tests/test_tasks.py."""

from __future__ import annotations

import pytest

from ota_skill.sim.poses import in_box, to_local
from ota_skill.tasks import _grill as grill

from .conftest import pixels_of, run_demo


def test_chicken_starts_in_the_table_area(make_env):
    env = make_env("meat_on_grill", render_backend="none", obs_mode="state_dict")
    for seed in range(5):
        env.reset(seed=seed)
        assert in_box(to_local(env.unwrapped.grill.pose, env.unwrapped.chicken.pose.p), grill.TABLE_AREA)[0]


@pytest.mark.parametrize("seed", [0, 1])
def test_overhead_loses_the_chicken_under_the_roof(make_env, seed):
    env = make_env("meat_on_grill", camera_set="front+overhead+wrist+active", render_backend="cpu")
    obs, _ = env.reset(seed=seed)
    # on the table the chicken is in the overhead view (the hand, parked above the workspace at the
    # start, can cover part of it: seed 1 shows 4 pixels), and hidden once it is under the roof
    assert pixels_of(env, obs, "overhead", "chicken") > 0 and pixels_of(env, obs, "front", "chicken") > 5
    success, _ = run_demo(env, seed)
    assert success
    obs = env.unwrapped.get_obs()
    assert pixels_of(env, obs, "overhead", "chicken") == 0
    assert pixels_of(env, obs, "front", "chicken") > 5
