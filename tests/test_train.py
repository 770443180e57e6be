"""Method configs, the two-layer stack, and the trainer at the smoke profile (train, load, kill, resume)."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pandas as pd
import pytest
import torch

from ota_skill import names
from ota_skill.agents.checkpoint import CHECKPOINT, read_checkpoint
from ota_skill.agents.losses import cross_entropy
from ota_skill.agents.methods import ADDED_FIELD_DEFAULTS, BASELINES_DIR, MethodConfig, load_method
from ota_skill.agents.stack import Stack, TrainedPolicy, load_policy
from ota_skill.sim.active_env import Phase
from ota_skill.train import main
from ota_skill.training.config import resolve, run_config
from ota_skill.training.profiles import CPU_RECIPE, PROFILES
from ota_skill.training.trainer import train

TASK = "press_switch"


# -- configs ------------------------------------------------------------------------------------------
def test_every_method_has_a_config_and_files_match_the_names():
    files = {p.stem for p in BASELINES_DIR.glob("*.json")}
    assert set(names.METHODS) <= files and files <= set(names.KNOWN_METHODS)
    for method in names.KNOWN_METHODS:
        cfg = load_method(method)
        assert cfg.name == method and cfg.description
        if method in names.ABLATIONS:
            assert (cfg.align, cfg.augmentation, cfg.aux_rewards) == names.ABLATIONS[method]
        if method in names.DEMO_VARIANTS:
            assert cfg.demos == names.DEMO_VARIANTS[method]


def test_method_switches():
    ours, rnd, bc, oracle = (load_method(m) for m in ("ours", "random_active", "bc_active", "oracle"))
    assert ours.active and ours.choose_view and ours.align and ours.augmentation and ours.aux_rewards
    assert ours.demos == 30 and ours.updates == 40_000 and ours.batch_size == 128 and ours.width == 64
    assert rnd.nbv_lr == 0 and rnd.nbp_lr == ours.nbp_lr
    assert bc.loss == "bc" and not bc.online
    assert oracle.camera_set == "all" and not oracle.choose_view
    for cams in ("front", "overhead", "wrist", "front_wrist"):
        c2f = load_method(f"c2f_{cams}")
        assert c2f.cameras == tuple(cams.split("_")) and not c2f.choose_view and not c2f.aux_rewards


def test_config_errors():
    values = load_method("ours").to_dict()
    with pytest.raises(ValueError, match="unknown fields"):
        MethodConfig.from_dict({**values, "learning_rate": 1.0})
    with pytest.raises(ValueError, match="active camera"):
        MethodConfig.from_dict({**values, "camera_set": "front"})
    with pytest.raises(ValueError, match=r"missing fields \['width'\]"):
        MethodConfig.from_dict({k: v for k, v in values.items() if k != "width"})
    # a config stored before the large-margin fields existed reads as the loss it trained with (off)
    stored = MethodConfig.from_dict({k: v for k, v in values.items() if k not in ADDED_FIELD_DEFAULTS})
    assert stored == load_method("ours") and stored.nbp_margin_lambda == 0.0
    with pytest.raises(ValueError, match="unknown method"):
        load_method("nope")
    with pytest.raises(ValueError, match="unknown profile"):
        resolve("ours", "nope")


def test_profiles_override_scale_and_learning_rates_only():
    paper, quick = resolve("ours", "paper"), resolve("ours", "quick")
    assert paper == load_method("ours")
    released = dict(loss="td", ce_lambda=0.0, roi_label_jitter=True, roi_jitter=0.65, nbv_margin_lambda=0.0,
                    nbp_margin_lambda=0.0, lr_schedule="constant", lr_warmup=0, nbv_lr=5e-4, nbp_lr=5e-4,
                    grad_clip=0.01, l1_lambda=1.0, n_step=1, tau=0.0025, batch_size=128, updates=40000, width=64,
                    replay_alpha=0.7, replay_beta=1.0, proprio_quaternion="w",
                    demo_balance=False, voxel_head=False, augment_tails=True,
                    demo_keyframes=0, demo_shift=0.0)
    assert {k: getattr(paper, k) for k in released} == released  # paper keeps the released objective exactly
    assert quick.width == PROFILES["quick"].overrides["width"] and quick.updates < paper.updates
    scale = PROFILES["quick"].lr_scale
    assert (quick.nbv_lr, quick.nbp_lr) == (scale * paper.nbv_lr, scale * paper.nbp_lr)
    assert (quick.gamma, quick.tau, quick.replay_alpha) == (paper.gamma, paper.tau, paper.replay_alpha)
    assert resolve("random_active", "quick").nbv_lr == 0
    variant = replace(PROFILES["quick"], name="quick-400", overrides={**PROFILES["quick"].overrides, "updates": 400})
    assert resolve("ours", variant) == replace(quick, updates=400)
    assert run_config("press_switch", "ours", 0, variant)["profile"] == "quick-400" and "quick-400" not in PROFILES
    assert resolve("ours", "smoke").demos == PROFILES["smoke"].max_demos


# -- the stack ----------------------------------------------------------------------------------------
def fake_obs(cameras, phase: Phase, n: int = 2, gen=None) -> dict:
    """A raw ManiSkill-like observation: a flat floor 1 m below each camera looking down."""
    size = 8
    k = torch.tensor([[8.0, 0, 4], [0, 8.0, 4], [0, 0, 1]]).expand(n, 3, 3)
    e = torch.cat([torch.diag(torch.tensor([1.0, -1.0, -1.0])), torch.tensor([[0.0], [0.0], [1.0]])], 1).expand(n, 3, 4)
    data = {c: {"rgb": torch.randint(0, 255, (n, size, size, 3), dtype=torch.uint8, generator=gen),
                "depth": torch.full((n, size, size, 1), 1000, dtype=torch.int16)} for c in cameras}
    param = {c: {"intrinsic_cv": k, "extrinsic_cv": e} for c in cameras}
    extra = {"tcp_pose": torch.tensor([[0.0, 0.0, 0.3, 0, 1, 0, 0]]).repeat(n, 1),
             "gripper_open": torch.ones(n), "finger_qpos": torch.full((n, 2), 0.04),
             "camera": torch.tensor([[0.7, 0.3]]).repeat(n, 1), "phase": torch.full((n,), float(phase))}
    return {"sensor_data": data, "sensor_param": param, "extra": extra}


@pytest.mark.parametrize("method", ["ours", "c2f_front_wrist", "oracle"])
def test_stack_acts_in_both_phases(method):
    cfg = resolve(method, "smoke")
    stack = Stack(cfg)
    stack.build(training=False)
    policy = TrainedPolicy(stack)
    policy.reset()
    gen = torch.Generator().manual_seed(0)
    if cfg.active:
        view = policy.observe(fake_obs(cfg.cameras, Phase.OBSERVE, gen=gen))
        assert view.shape == (2, 2) and policy.roi.shape == (2, 3)
        stack.grid.validate(view)
        with pytest.raises(RuntimeError, match="observe phase"):
            policy.act(fake_obs(cfg.cameras, Phase.OBSERVE, gen=gen))
    else:
        with pytest.raises(RuntimeError, match="fixed cameras"):
            policy.observe(fake_obs(cfg.cameras, Phase.OBSERVE, gen=gen))
    pose = policy.act(fake_obs(cfg.cameras, Phase.ACT, gen=gen))
    assert pose.shape == (2, 8) and torch.isfinite(pose).all()
    assert torch.allclose(pose[:, 3:7].norm(dim=-1), torch.ones(2), atol=1e-5)
    assert ((policy.roi - pose[:, :3]).norm(dim=-1) <= 0.15 * math.sqrt(3) + 1e-4).all()   # inside the ROI crop
    assert stack.step_rows["nbv_head_bins"].shape == ((2, 2) if cfg.choose_view else (2, 0))


def test_cross_entropy_known_answer():
    q_map, head_q = torch.zeros(3, 16, 16, 16), torch.zeros(3, 74)
    index, bins = torch.tensor([[1, 2, 3]] * 3), torch.tensor([[5, 1]] * 3)
    expected = (math.log(16 ** 3) + math.log(72) + math.log(2)) / 3
    assert cross_entropy(q_map, head_q, index, bins, (72, 2)).tolist() == pytest.approx([expected] * 3)
    q_map[:, 1, 2, 3], head_q[:, 5], head_q[:, 73] = 50.0, 50.0, 50.0
    assert cross_entropy(q_map, head_q, index, bins, (72, 2)).max() < 1e-6


# -- the trainer --------------------------------------------------------------------------------------
def rows(run_dir):
    return [json.loads(x) for x in (run_dir / "metrics.jsonl").read_text().splitlines()]


@pytest.fixture(scope="module")
def ours_run(tmp_path_factory):
    """One smoke run of Ours, shared by the tests that only read it."""
    return train(TASK, "ours", 0, "smoke", tmp_path_factory.mktemp("ours") / "run", progress=False)


@pytest.mark.parametrize("method", ["ours", "c2f_front", "bc_active", "ours_demos0"])
def test_smoke_training_leaves_a_loadable_run(method, tmp_path, ours_run):
    run = ours_run if method == "ours" else train(TASK, method, 0, "smoke", tmp_path / method, progress=False)
    cfg = resolve(method, "smoke")
    saved = json.loads((run / "config.json").read_text())
    assert saved["profile"] == "smoke" and saved["method"] == method and saved["config"] == cfg.to_dict()
    _, meta = read_checkpoint(run)
    assert meta["updates"] == cfg.updates and meta["finished"]
    log = [r for r in rows(run) if "losses/nbp/total" in r or "losses/nbp/bc" in r]
    assert [r["update"] for r in log] == list(range(1, cfg.updates + 1))
    if cfg.online:
        assert meta["online_transitions"] * cfg.replay_ratio >= cfg.batch_size * cfg.updates
        assert meta["episodes"] >= 1
    else:
        assert meta["online_transitions"] == 0
    policy = load_policy(run)
    assert policy.meta["method"] == method and policy.camera_set == cfg.camera_set
    assert not policy.stack.nbp.layer.training


def test_policy_drives_the_env(ours_run, make_env):
    from ota_skill.training.envs import TRAIN_OBS_MODE

    policy = load_policy(ours_run)
    env = make_env(TASK, camera_set=policy.camera_set, obs_mode=TRAIN_OBS_MODE, render_backend="cpu")
    obs, _ = env.reset(seed=123)
    policy.reset()
    obs, *_ = env.step({"view": policy.observe(obs)})
    obs, _, terminated, truncated, info = env.step({"pose": policy.act(obs)})
    assert "success" in info and policy.roi.shape == (1, 3)


def test_evaluate_plays_a_run_on_its_training_scenes_and_breaks_it_down_per_waypoint(ours_run, tmp_path, capsys):
    from ota_skill.evaluate import main as evaluate_main

    steps = tmp_path / "steps.csv"
    assert evaluate_main(["--run", str(ours_run), "--scenes", "train", "--episodes", "1", "--waypoints",
                          "--steps", str(steps)]) == 0
    out = capsys.readouterr().out
    assert "its training scenes (env seeds 0-0), 1 episodes, 6 updates" in out
    table = pd.read_csv(steps)
    assert len(table) >= 1 and set(table.seed) == {0} and table.step.tolist() == list(range(len(table)))
    assert table.waypoint.iloc[0] in out and {"position_cm", "rotation_deg", "gripper_right", "passed"} <= set(table)
    with pytest.raises(SystemExit):  # the smoke run trained on 2 demos: there is no third training scene
        evaluate_main(["--run", str(ours_run), "--scenes", "train", "--episodes", "3"])
    assert "trained on 2 demos" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        evaluate_main(["--run", str(ours_run), "--updates", "5"])
    assert "keeps checkpoints at" in capsys.readouterr().err


def test_rotation_error_known_answers():
    from ota_skill.training.accuracy import rotation_error_deg
    a = torch.tensor([[0, 36, 0], [0, 36, 0], [0, 36, 0], [10, 18, 0]])
    b = torch.tensor([[0, 36, 0], [0, 36, 1], [0, 36, 36], [10, 18, 0]])
    assert torch.allclose(rotation_error_deg(a, b, 5.0), torch.tensor([0.0, 5.0, 180.0, 0.0], dtype=torch.float64),
                          atol=0.01)  # the bins' quaternions are float32


def test_keyframe_accuracy_scores_every_layer_and_waypoint_group(ours_run):
    from ota_skill.training.accuracy import keyframe_accuracy
    out = keyframe_accuracy(load_policy(ours_run), TASK, [0, 1])
    assert out["transitions"] == out["transitions/final"] + out["transitions/other"] > 0
    for key in ("nbv/voxel_within_1", "nbp/voxel_within_1", "nbp/rotation", "nbp/gripper",
                "nbp/final/rotation", "nbp/other/voxel"):
        assert 0.0 <= out[key] <= 1.0, key
    assert 0.0 <= out["nbp/rotation_error_deg"] <= 180.0
    assert out["nbp/rotation"] < 1.0 or out["nbp/rotation_error_deg"] < 0.01
    stack = load_policy(ours_run).stack  # the keyframe's own voxel centre is within half a voxel's diagonal
    voxel_m = stack.config.roi_size / stack.nbp.layer_config.voxel_size
    assert out["nbp/label_position_error_cm"] <= 100 * 3 ** 0.5 / 2 * voxel_m + 1e-3
    assert out["nbp/position_error_cm"] >= 0.0 and out["nbp/chained_position_error_cm"] >= 0.0
    assert 0.0 <= out["nbp/chained_within_1"] <= 1.0


def test_fit_scores_train_and_heldout_demos(ours_run):
    from ota_skill.training.fit import FIT_SCORES, fit_scores
    out = fit_scores(load_policy(ours_run), TASK, demos=2, heldout=1)
    assert out["fit/train/transitions"] > 0 and out["fit/heldout/transitions"] > 0
    for part in ("train", "heldout"):
        for score in ("nbp/voxel_within_1", "nbp/rotation", "nbp/gripper", "nbv/voxel_within_1", "nbv/theta",
                      "nbp/first/chained_within_1", "nbv/first/phi"):
            assert 0.0 <= out[f"fit/{part}/{score}"] <= 1.0, (part, score)
    assert 0.0 <= out["fit/heldout/nbp/would_execute"] <= 1.0 and "fit/train/nbp/would_execute" not in out
    assert {k.split("/", 2)[2] for k in out} <= {*FIT_SCORES, "transitions"}


def test_fit_rows_at_the_eval_counts_leave_the_training_as_it_was(ours_run, tmp_path):
    fit = replace(PROFILES["smoke"], fit_heldout=1, eval_at=(2,))
    run = train(TASK, "ours", 0, fit, tmp_path / "fit", progress=False)
    scored = [r for r in rows(run) if "fit/train/nbp/voxel_within_1" in r]
    assert [r["update"] for r in scored] == [2, PROFILES["smoke"].overrides["updates"]]
    assert all("fit/heldout/nbp/would_execute" in r for r in scored)
    from ota_skill.training.fit import logged_fit  # what a results row's fit columns read
    assert logged_fit(run, 2) == {"fit_train": scored[0]["fit/train/nbp/voxel_within_1"],
                                  "fit_heldout": scored[0]["fit/heldout/nbp/voxel_within_1"],
                                  "fit_rotation_deg": scored[0]["fit/train/nbp/rotation_error_deg"],
                                  "fit_gripper": scored[0]["fit/train/nbp/gripper"]}
    assert 0.0 <= logged_fit(run, 2)["fit_rotation_deg"] <= 180.0 and 0.0 <= logged_fit(run, 2)["fit_gripper"] <= 1.0
    assert logged_fit(run, 3) == {} and logged_fit(ours_run, 2) == {}
    (with_fit, _), (without, _) = read_checkpoint(run), read_checkpoint(ours_run)
    assert with_fit.keys() == without.keys() and all(torch.equal(with_fit[k], without[k]) for k in without)


def test_logged_fit_reads_the_fit_row_at_its_updates_and_leaves_out_what_it_lacks(tmp_path):
    from ota_skill.leaderboard.schema import LOGGED_FIT
    from ota_skill.training.fit import LOGGED, logged_fit
    assert tuple(LOGGED) == LOGGED_FIT  # every column the results row takes from the fit row, in its order
    rows = [{"update": 4, "train/loss": 1.0},
            {"update": 4, "fit/train/nbp/voxel_within_1": 0.5, "fit/train/nbp/rotation_error_deg": 7.5,
             "fit/train/nbp/gripper": 0.75, "fit/heldout/nbp/voxel_within_1": 0.25},
            {"update": 8, "fit/train/nbp/voxel_within_1": 0.9}]  # a fit row of an older trainer: voxels only
    (tmp_path / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert logged_fit(tmp_path, 4) == {"fit_train": 0.5, "fit_heldout": 0.25, "fit_rotation_deg": 7.5,
                                       "fit_gripper": 0.75}
    assert logged_fit(tmp_path, 8) == {"fit_train": 0.9}
    assert logged_fit(tmp_path, 6) == {} and logged_fit(tmp_path / "none", 4) == {}


def test_a_profile_refuses_negative_training_scenes():
    assert replace(PROFILES["smoke"], train_scenes=2).train_scenes == 2
    with pytest.raises(ValueError, match="train_scenes must be >= 0"):
        replace(PROFILES["smoke"], train_scenes=-1)


def test_the_cosine_schedule_sets_each_update_s_learning_rate(tmp_path):
    import numpy as np

    from ota_skill.training.demo_replay import demo_episodes
    from ota_skill.training.trainer import Trainer
    prof = replace(PROFILES["smoke"], overrides={**PROFILES["smoke"].overrides, "lr_schedule": "cosine",
                                                 "lr_warmup": 2, "online": False})
    cfg = resolve("ours", prof)
    trainer = Trainer(cfg, prof, tmp_path, np.random.default_rng(0), "cpu", None)
    try:
        trainer.fill(TASK, demo_episodes(TASK, cfg.demos), np.random.default_rng(1))
        rates = []
        for _ in range(cfg.updates):
            trainer.update()
            rates.append([a.layer.optimizer.param_groups[0]["lr"] / a.layer_config.lr
                          for a in (trainer.stack.nbv, trainer.stack.nbp)])
    finally:
        trainer.close()
    expected = [0.5, 1.0, *(0.5 * (1 + math.cos(math.pi * k / (cfg.updates - 2))) for k in range(cfg.updates - 2))]
    assert [r[0] for r in rates] == pytest.approx(expected) and [r[1] for r in rates] == pytest.approx(expected)


def test_the_cpu_recipe_changes_released_fields_of_every_method_at_quick_and_standard_and_paper_keeps_them():
    released = load_method("ours")
    assert all(getattr(released, k) != v for k, v in CPU_RECIPE.items())  # each entry is a change
    for method in names.METHODS:
        cfg = resolve(method, "standard")  # every method takes it (validated when resolved)
        assert {k: getattr(cfg, k) for k in CPU_RECIPE} == CPU_RECIPE
        assert {k: getattr(resolve(method, "quick"), k) for k in CPU_RECIPE} == CPU_RECIPE
        assert all(getattr(resolve(method, "paper"), k) == getattr(released, k) for k in CPU_RECIPE)
    # the ablation without demos takes the recipe but its demo rows, which it has none of
    no_demos = resolve("ours_demos0", "standard")
    assert no_demos.demo_keyframes == 0 and no_demos.ce_lambda == CPU_RECIPE["ce_lambda"]


def test_demo_keyframes_ride_beside_every_prioritised_batch(tmp_path):
    import numpy as np

    from ota_skill.training.demo_replay import demo_episodes
    from ota_skill.training.trainer import Trainer
    prof = replace(PROFILES["smoke"], overrides={**PROFILES["smoke"].overrides, "demo_keyframes": 3, "online": False})
    cfg = resolve("ours", prof)
    trainer = Trainer(cfg, prof, tmp_path, np.random.default_rng(0), "cpu", None)
    seen, update = [], trainer.stack.update
    trainer.stack.update = lambda step, batch: seen.append(batch["indices"].shape[0]) or update(step, batch)
    try:
        episodes = demo_episodes(TASK, cfg.demos)
        trainer.fill(TASK, episodes, np.random.default_rng(1))
        assert len(trainer.keyframes) == sum(len(ep.pose_actions) for ep in episodes)  # one row per waypoint
        trainer.update()
    finally:
        trainer.close()
    assert seen == [cfg.batch_size + 3]
    with pytest.raises(ValueError, match="demo_keyframes"):
        replace(cfg, demos=0)


class Kill(Exception):
    """Stands in for a kill signal."""


def test_resume_continues_from_the_checkpoint(tmp_path):
    run_dir = tmp_path / "run"
    first = PROFILES["smoke"].checkpoint_every

    def kill_after_first_checkpoint(event, counters):
        if event == "update" and counters["updates"] == first + 1:
            raise Kill

    with pytest.raises(Kill):
        train(TASK, "ours", 0, "smoke", run_dir, progress=False, callback=kill_after_first_checkpoint)
    _, meta = read_checkpoint(run_dir)
    assert meta["updates"] == first and not meta["finished"]
    assert max(r["update"] for r in rows(run_dir)) == first + 1     # one update logged after the checkpoint
    with pytest.raises(FileExistsError):
        train(TASK, "ours", 0, "smoke", run_dir, progress=False)
    seen = []
    train(TASK, "ours", 0, "smoke", run_dir, resume=True, progress=False,
          callback=lambda event, c: seen.append(c["updates"]) if event == "update" else None)
    total = resolve("ours", "smoke").updates
    assert seen == list(range(first + 1, total + 1))                 # continued, not restarted
    log = [r["update"] for r in rows(run_dir) if "losses/nbp/total" in r]
    assert log == list(range(1, total + 1))                          # the lost update is logged once
    assert read_checkpoint(run_dir)[1]["finished"]
    seen.clear()
    train(TASK, "ours", 0, "smoke", run_dir, resume=True, progress=False,
          callback=lambda event, c: seen.append(c["updates"]))
    assert seen == []                                                # a finished run resumes as a no-op


def test_resume_refuses_another_config(tmp_path):
    run_dir = train(TASK, "bc_active", 0, "smoke", tmp_path / "run", progress=False, use_wandb=True)  # disabled
    with pytest.raises(ValueError, match="differs"):
        train(TASK, "bc_active", 1, "smoke", run_dir, resume=True, progress=False)


def test_cli_rejects_an_unknown_method(capsys):
    with pytest.raises(SystemExit):
        main(["--task", TASK, "--method", "nope", "--profile", "smoke"])
    assert "unknown method" in capsys.readouterr().err


def test_checkpoint_holds_no_pickled_code(tmp_path):
    run_dir = train(TASK, "bc_active", 0, "smoke", tmp_path / "run", progress=False)
    assert (run_dir / CHECKPOINT).read_bytes()[:8] != b"\x80\x04\x95"   # not a pickle
    tensors, _ = read_checkpoint(run_dir)
    assert all(isinstance(v, torch.Tensor) for v in tensors.values())


def test_a_fixed_camera_run_learns_the_same_from_cached_and_rendered_demo_views(tmp_path):
    """The demos' fixed-camera pictures are rendered once and cached (`demos.views`): a run that reads them from the
    cache ends with the checkpoint, bit for bit, of the run that rendered them."""
    root = tmp_path / "demos"
    rendered = train(TASK, "c2f_front", 0, "smoke", tmp_path / "rendered", progress=False, demo_root=root)
    assert list(root.glob(f"{TASK}/*/views/front/seed_*.h5"))      # the first run cached what it rendered
    cached = train(TASK, "c2f_front", 0, "smoke", tmp_path / "cached", progress=False, demo_root=root)
    (a, meta_a), (b, meta_b) = read_checkpoint(rendered), read_checkpoint(cached)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert {k: v for k, v in meta_a.items() if k != "wall_s"} == {k: v for k, v in meta_b.items() if k != "wall_s"}
