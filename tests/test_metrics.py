"""Metrics on hand-made episodes whose values are worked out by hand below."""
import json
import math

import pytest

from ota_skill.evaluation.metrics import (
    EPISODE_METRICS,
    LOOKING,
    MAX_STEPS,
    METRICS,
    EpisodeRecord,
    aggregate,
    assig,
    camera_travel,
    episode_values,
    great_circle,
    summarise,
    target_visibility,
    views,
    views_per_success,
)


def episode(length: int, end: str, interacted: list[bool], before=(), after=(), initial=(), statuses=None,
            viewpoints=None) -> EpisodeRecord:
    """An episode with every executor step `reached` unless `statuses` says otherwise."""
    return EpisodeRecord(
        success=end == "success", length=length, end=end,
        statuses=statuses or ["reached"] * length, interacted=interacted,
        entropy_before=list(before), entropy_after=list(after), entropy_initial=list(initial),
        viewpoints=viewpoints if viewpoints is not None else [(0.5, 0.1 * t) for t in range(length)])


# A: success in 3 steps, first interaction at step 2.  dE = .3 + .1 + 0 = .4; dE_init = .3 + .2 + .1 = .6
A = episode(3, "success", [False, True, True], [.9, .8, .7], [.6, .7, .7], [.9, .9, .8])
# B: timeout, never interacts, the view never helps.  dE = 0; dE_init = 0
B = episode(10, "timeout", [False] * 10, [.5] * 10, [.5] * 10, [.5] * 10)
# C: IK failure at step 4 after interacting at step 1.  dE = .2 + 0 + 0 - .1 = .1; dE_init = .2 + .2 + .2 + .1 = .7
C = episode(4, "execution_failure", [True, False, False, False], [.8, .6, .6, .6], [.6, .6, .6, .7], [.8] * 4,
            statuses=["reached", "reached", "reached", "ik_failed"])
# D: success in one interacting step.  dE = .5; dE_init = .5
D = episode(1, "success", [True], [1.0], [.5], [1.0])


def test_summarise_hand_computed():
    got = summarise([A, B, C, D])
    expected = {
        "sr": 2 / 4,
        "el": (3 + 10 + 10 + 1) / 4,  # the timeout and the execution failure count MAX_STEPS
        "ef": 1 / 4,
        "to": 1 / 4,
        "fi": (2 + 10 + 1 + 1) / 4,  # B never interacts: MAX_STEPS
        "ni": (1 + 10 + (3 + 6) + 0) / 4,  # C: 3 idle steps taken + 6 untaken after its failure
        "assig": (.4 + 0 + .1 + .5) / 4,
        "assig_max": .5,
        "aiig": (.6 + 0 + .7 + .5) / 4,
        "aiig_max": .7,
    }
    assert set(got) == set(METRICS) | set(LOOKING)
    assert {m: got[m] for m in METRICS} == pytest.approx(expected)


def test_unmeasured_entropy_is_nan_and_mixing_is_an_error():
    fixed = episode(2, "success", [True, True], viewpoints=[])
    s = summarise([fixed, fixed])
    assert math.isnan(s["assig"]) and math.isnan(s["aiig"]) and math.isnan(s["aiig_max"])
    assert s["sr"] == 1.0 and s["el"] == 2.0
    no_initial = episode(1, "success", [True], [1.0], [.5])
    assert summarise([no_initial])["assig"] == pytest.approx(.5) and math.isnan(summarise([no_initial])["aiig"])
    with pytest.raises(ValueError, match="some episodes but not others"):
        assig([fixed, D])


def test_summarise_rejects_empty_and_foreign_input():
    with pytest.raises(ValueError, match="no episode records"):
        summarise([])
    with pytest.raises(ValueError, match="EpisodeRecord"):
        summarise([A.to_dict()])


def test_aggregate_mean_and_population_std():
    seeds = [dict.fromkeys(METRICS, 0.5), dict.fromkeys(METRICS, 1.0)]
    agg = aggregate(seeds)
    assert agg["sr"] == pytest.approx({"mean": 0.75, "std": 0.25})
    assert set(agg) == set(METRICS)
    with pytest.raises(ValueError, match="at least one seed"):
        aggregate([])
    with pytest.raises(ValueError, match="lack"):
        aggregate([{"sr": 1.0}])


def test_json_round_trip():
    full = EpisodeRecord(**{**A.__dict__, "env_seed": 10_000, "initial_viewpoint": (0.6, 0.0),
                            "targets": [(0.1, 0.0, 0.2, 1.0, 0.0, 0.0, 0.0, 1.0)] * 3, "position_errors": [0.01] * 3,
                            "rotation_errors": [0.02] * 3, "rewards": [0.0, 0.0, 1.0],
                            "waypoints": ["above", "behind", "push"], "target_objects": ["lever"] * 3,
                            "visibility": [1.0, 0.5, 0.25]})
    for r in (A, B, C, D, full, episode(2, "success", [True, True], viewpoints=[])):
        assert EpisodeRecord.from_dict(json.loads(json.dumps(r.to_dict()))) == r
    with pytest.raises(ValueError, match="unknown keys"):
        EpisodeRecord.from_dict({**A.to_dict(), "reward": 1.0})
    with pytest.raises(ValueError, match="missing"):
        EpisodeRecord.from_dict({k: v for k, v in A.to_dict().items() if k != "end"})


@pytest.mark.parametrize("changes, message", [
    ({"end": "crashed", "success": False}, "end must be one of"),
    ({"length": 0, "statuses": [], "interacted": []}, "length must be an int in 1..10"),
    ({"length": MAX_STEPS + 1}, "length must be an int"),
    ({"length": 2.0}, "length must be an int"),
    ({"success": True}, "contradicts"),
    ({"success": 1}, "success must be a bool"),
    ({"statuses": ["reached"] * 3}, "statuses has 3 entries for length 2"),
    ({"interacted": [True]}, "interacted has 1 entries"),
    ({"interacted": [1, 0]}, "interacted must hold bools"),
    ({"entropy_before": [.5]}, "entropy_before has 1 entries"),
    ({"entropy_before": [.5, .5]}, "both be given or both be empty"),
    ({"entropy_before": [.5, math.nan], "entropy_after": [.5, .5]}, "finite"),
    ({"viewpoints": [(0.1, 0.2)]}, "viewpoints has 1 entries"),
    ({"viewpoints": [(0.1,), (0.1, 0.2)]}, "pairs"),
    ({"statuses": ["reached", "collided"]}, "unknown executor status 'collided'"),
    ({"end": "execution_failure"}, "must end on a failed executor status"),
    ({"end": "timeout"}, "a timeout uses all 10 steps"),
    ({"env_seed": -1}, "env_seed must be None or an int"),
    ({"env_seed": True}, "env_seed must be None or an int"),
    ({"initial_viewpoint": (0.5,)}, "initial_viewpoint must be empty or a finite"),
    ({"initial_viewpoint": (0.5, 0.1)}, "no viewpoints"),
    ({"targets": [(0.0,) * 8]}, "targets has 1 entries"),
    ({"targets": [(0.0,) * 7] * 2}, "finite 8-vectors"),
    ({"targets": [(math.inf,) + (0.0,) * 7] * 2}, "finite 8-vectors"),
    ({"position_errors": [0.1, -0.1]}, "position_errors must hold finite numbers >= 0"),
    ({"rotation_errors": [0.1, math.nan]}, "rotation_errors must hold finite"),
    ({"rewards": [0.0, math.inf]}, "rewards must hold finite"),
    ({"waypoints": ["grasp", ""], "target_objects": ["a", "b"]}, "waypoints must hold non-empty names"),
    ({"waypoints": ["grasp", "lift"]}, "both be given or both be empty"),
    ({"visibility": [0.5, 1.5]}, r"visibility must hold shares in \[0, 1\]"),
])
def test_invalid_records_are_rejected(changes, message):
    base = {"success": False, "length": 2, "end": "execution_failure", "statuses": ["reached", "not_reached"],
            "interacted": [False, True]}
    if changes.get("end") == "execution_failure":
        base["statuses"] = ["reached", "reached"]
    with pytest.raises(ValueError, match=message):
        EpisodeRecord(**{**base, **changes})


# ---- per-episode values and what looking costs ------------------------------------------------------

def test_episode_values_average_to_their_metrics():
    records = [EpisodeRecord(**{**r.__dict__, "visibility": [0.25 * (t % 5) for t in range(r.length)]})
               for r in (A, B, C, D)]
    got = summarise(records)
    for metric in EPISODE_METRICS:
        values = episode_values(metric, records)
        assert values is not None and len(values) == 4
        assert sum(values) / 4 == pytest.approx(got[metric]), metric
    assert episode_values("el", records) == [3.0, 10.0, 10.0, 1.0]
    with pytest.raises(ValueError, match="not a per-episode mean"):
        episode_values("assig_max", records)


def test_great_circle_on_known_viewpoints():
    r = math.radians
    assert great_circle((r(30), r(0)), (r(60), r(0))) == pytest.approx(r(30))  # along a meridian
    assert great_circle((r(90), r(0)), (r(90), r(90))) == pytest.approx(r(90))  # along the equator
    assert great_circle((r(10), r(-135)), (r(10), r(45))) == pytest.approx(r(20))  # over the pole
    assert great_circle((r(40), r(20)), (r(40), r(20))) == 0.0


def test_camera_travel_views_and_views_per_success():
    r = math.radians
    # from the reset view (35, 0) to (35, 90) deg and back to (35, 0): twice the angle between them
    leg = math.degrees(great_circle((r(35), 0.0), (r(35), r(90))))
    there_and_back = episode(2, "success", [False, True], viewpoints=[(r(35), r(90)), (r(35), 0.0)])
    there_and_back = EpisodeRecord(**{**there_and_back.__dict__, "initial_viewpoint": (r(35), 0.0)})
    stays = EpisodeRecord(**{**B.__dict__, "viewpoints": [(r(35), 0.0)] * 10, "initial_viewpoint": (r(35), 0.0)})
    assert camera_travel([there_and_back, stays]) == pytest.approx((2 * leg + 0.0) / 2)
    assert leg == pytest.approx(2 * math.degrees(math.asin(math.sin(r(35)) * math.sin(r(45)))))  # chord -> arc
    assert views([there_and_back, stays]) == (2 + 10) / 2
    assert views_per_success([there_and_back, stays]) == 12  # 12 views, one success
    assert math.isnan(views_per_success([stays]))
    fixed = episode(2, "success", [True, True], viewpoints=[])
    assert math.isnan(camera_travel([fixed])) and views([fixed]) == 2
    with pytest.raises(ValueError, match="some episodes but not others"):
        camera_travel([fixed, there_and_back])


def test_target_visibility_is_a_mean_of_episode_means():
    seen = EpisodeRecord(**{**A.__dict__, "visibility": [1.0, 0.5, 0.0]})  # episode mean 0.5
    once = EpisodeRecord(**{**D.__dict__, "visibility": [1.0]})
    assert target_visibility([seen, once]) == pytest.approx(0.75)
    assert math.isnan(target_visibility([A, D]))
    with pytest.raises(ValueError, match="some episodes but not others"):
        target_visibility([seen, D])
