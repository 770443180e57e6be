"""The evaluation protocol on policies with known outcomes: scripted success, timeout, execution failure,
blocked motions that do not end the episode."""

import importlib.util
import math
from pathlib import Path

import pandas as pd
import pytest
import torch
from safetensors.torch import load_file

from ota_skill import tasks
from ota_skill.evaluation.episodes import read_records
from ota_skill.evaluation.evaluator import evaluate, run_episode, run_episodes
from ota_skill.evaluation.metrics import summarise
from ota_skill.protocol import EVAL_SEED_BASE, eval_seeds


class Scripted:
    """Privileged test policy: the task's own demo keyframes, one per step."""

    camera_set = "active"

    def __init__(self, env):
        self.env, self.plan = env.unwrapped, []

    def reset(self):
        self.plan = list(self.env.demo_keyframes())

    def observe(self, obs):
        return self.plan[0].view

    def act(self, obs):
        kf = self.plan.pop(0)
        return torch.cat([kf.pose, kf.gripper_open[:, None]], -1)


class Hold:
    """Looks from a fixed viewpoint and keeps the tool where it is: never interacts."""

    camera_set = "active"

    def __init__(self, env):
        self.env = env.unwrapped

    def reset(self):
        pass

    def observe(self, obs):
        return torch.tensor([[math.radians(40), math.radians(30)]])

    def act(self, obs):
        return torch.cat([obs["extra"]["tcp_pose"], torch.ones(1, 1)], -1)


class OutOfReach(Hold):
    """Asks for a far corner of the workspace: the executor reports ik_failed."""

    def act(self, obs):
        return torch.tensor([[0.5, 0.5, 0.85, 0, 1, 0, 0, 1]])


class PressDown(Hold):
    """Pushes the tool down onto the switch box at every step: the motion is blocked each time."""

    def act(self, obs):
        pose = self.env.demo_keyframes()[-1].pose.clone()
        pose[:, 2] = 0.0
        return torch.cat([pose, torch.ones(1, 1)], -1)


@pytest.fixture
def env(make_env):
    return make_env("press_switch", render_backend="cpu")


def test_eval_seeds_are_fixed_and_disjoint_from_demo_seeds():
    assert eval_seeds(0, 3) == [EVAL_SEED_BASE, EVAL_SEED_BASE + 1, EVAL_SEED_BASE + 2]
    assert set(eval_seeds(1, 100)).isdisjoint(eval_seeds(0, 100)) and min(eval_seeds(0, 1)) >= 1000
    with pytest.raises(ValueError):
        eval_seeds(-1, 3)


def test_scripted_policy_succeeds_and_records_entropies(env):
    records = evaluate(Scripted(env), "press_switch", seed_index=0, episodes=2, env=env)
    assert all(r.success and r.end == "success" for r in records)
    r = records[0]
    assert r.length == 3 and r.statuses[-1] == "reached" and r.interacted[-1]
    assert len(r.entropy_before) == len(r.entropy_after) == len(r.entropy_initial) == 3
    assert all(0.0 <= e <= 1.0 for e in r.entropy_before + r.entropy_after)
    assert len(r.viewpoints) == 3
    assert summarise(records)["sr"] == 1.0
    # what else an episode records: each waypoint reached in turn, within the executor's tolerances
    assert [r.env_seed for r in records] == eval_seeds(0, 2)
    assert r.initial_viewpoint == tuple(env.unwrapped.grid.initial()[0].tolist())
    assert r.waypoints == ("above", "behind", "push") and set(r.target_objects) == {"lever"}
    assert r.rewards == (0.0, 0.0, 1.0)
    assert max(r.position_errors) < 0.01 and max(r.rotation_errors) < math.radians(5)
    assert len(r.targets) == 3 and all(len(t) == 8 and t[7] == 0.0 for t in r.targets)  # pushed with closed fingers
    assert len(r.visibility) == 3 and all(0.0 <= v <= 1.0 for v in r.visibility) and r.visibility[0] > 0.5


def test_holding_still_times_out_without_interaction(env):
    record = run_episode(env, Hold(env), seed=EVAL_SEED_BASE)
    assert record.end == "timeout" and record.length == 10 and not any(record.interacted)
    assert set(record.waypoints) == {"above"} and record.rewards == (0.0,) * 10  # never gets to the first waypoint
    m = summarise([record])
    assert (m["sr"], m["to"], m["el"], m["ni"], m["fi"]) == (0.0, 1.0, 10.0, 10.0, 10.0)


def test_unreachable_target_ends_in_execution_failure(env):
    record = run_episode(env, OutOfReach(env), seed=EVAL_SEED_BASE)
    assert record.end == "execution_failure" and record.length == 1 and record.statuses == ("ik_failed",)
    assert len(record.targets) == 1 and record.targets[0] == pytest.approx((0.5, 0.5, 0.85, 0, 1, 0, 0, 1))
    assert record.position_errors[0] > 0.5  # the arm did not move
    assert summarise([record])["ef"] == 1.0


def test_blocked_motions_are_recorded_and_the_episode_goes_on(env):
    record = run_episode(env, PressDown(env), seed=EVAL_SEED_BASE)
    assert record.end == "timeout" and record.length == 10
    assert set(record.statuses) == {"not_reached"}
    assert min(record.position_errors) > 0.01  # blocked above its target (z = 0), farther than the tolerance
    assert all(t[2] == 0.0 for t in record.targets)
    assert summarise([record])["ef"] == 0.0


def test_every_executor_status_has_a_metrics_name():
    from ota_skill.evaluation.evaluator import STATUS_NAMES
    from ota_skill.evaluation.metrics import EXECUTOR_STATUSES
    assert tuple(STATUS_NAMES.values()) == EXECUTOR_STATUSES


EXAMPLE = Path(__file__).parents[1] / "leaderboard" / "submissions" / "scripted_waypoints"
LEADERBOARD = Path(__file__).parents[1] / "leaderboard"
COMMITTED_THREADS = 2
"""Torch threads of the evaluation that wrote the example's committed episodes (its row's device: 2 torch threads)."""


def test_one_env_at_a_time_gives_the_committed_records():
    """`run_episodes` at num_envs = 1 reproduces the example submission's committed press_switch episodes.

    On a new env, the first two: the simulator carries some state across resets (the shared env of the other
    tests gives other digits), and from the third episode on the committed scenes differ in the 8th digit, as the
    env that wrote them had run the submission's validation episodes first."""
    env = tasks.make("press_switch", render_backend="cpu")
    spec = importlib.util.spec_from_file_location("example_policy", EXAMPLE / "policy.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    policy = module.ScriptedWaypoints(load_file(str(EXAMPLE / "weights.safetensors")), "press_switch")
    policy.bind(env)
    rows = pd.read_csv(LEADERBOARD / "results.csv")
    row = rows[(rows.method == "scripted_waypoints") & (rows.task == "press_switch") & (rows.profile == "quick")]
    assert row.device.item().endswith(f"{COMMITTED_THREADS} torch threads")
    context, committed = read_records(LEADERBOARD / "episodes" / "quick" / f"{row.run_id.item()}.jsonl")
    assert (context["method"], context["task"], context["seed"]) == ("scripted_waypoints", "press_switch", 0)
    threads = torch.get_num_threads()
    torch.set_num_threads(COMMITTED_THREADS)  # the ROI entropies' float32 sums depend on the thread count
    try:
        records = run_episodes(env, policy, eval_seeds(0, 2))
    finally:
        torch.set_num_threads(threads)
        env.close()
    assert records == committed[:2]


def test_evaluate_refuses_a_bad_env_count(env):
    with pytest.raises(ValueError, match="num_envs"):
        evaluate(Hold(env), "press_switch", 0, 1, num_envs=0)
