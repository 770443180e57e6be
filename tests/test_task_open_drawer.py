"""OpenDrawer's occlusion: the overhead camera cannot see the bottom drawer; front and the demo view can."""

import pytest

from .conftest import pixels_of


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_overhead_never_sees_the_bottom_drawer(make_env, seed):
    env = make_env("open_drawer", camera_set="front+overhead+wrist+active", render_backend="cpu")
    obs, _ = env.reset(seed=seed)
    assert pixels_of(env, obs, "overhead", "drawer_bottom") == 0
    kf = env.unwrapped.demo_keyframes()[0]
    env.unwrapped.set_viewpoint(kf.view)
    obs = env.unwrapped.get_obs()
    assert pixels_of(env, obs, "active", "drawer_bottom") > 20  # the demo viewpoint looks at the handle
