"""Training profiles: one home (`ota_skill.training.profiles`), overrides of real config fields, and what each changes
against the released settings written where the leaderboard shows its budget."""

from dataclasses import fields

import pandas as pd

from ota_skill.agents.methods import MethodConfig, load_method
from ota_skill.leaderboard import tables
from ota_skill.training import profiles
from ota_skill.training.config import resolve


def test_overrides_name_method_config_fields():
    known = {f.name for f in fields(MethodConfig)}
    for p in profiles.PROFILES.values():
        assert set(p.overrides) <= known, f"{p.name}: unknown fields {set(p.overrides) - known}"


def test_describe_lists_every_change_against_the_released_config():
    assert profiles.describe("paper") == "the released settings"
    released = load_method("ours")
    quick = profiles.PROFILES["quick"]
    text = profiles.describe("quick")
    for k, v in quick.overrides.items():
        if getattr(released, k) != v:
            assert f"{k} {v} (released {getattr(released, k)})" in text
    assert f"learning rates x{quick.lr_scale:g}" in text
    cfg = resolve("ours", "quick")
    assert cfg.nbp_lr == released.nbp_lr * quick.lr_scale


def test_settings_line_says_what_the_profile_changes():
    df = pd.DataFrame([dict(profile="quick", updates=200, demos=30, seed=0, episodes=10, device="cpu: 2 cores",
                            submission=False)])
    assert profiles.describe("quick") in tables.settings_line(df)
