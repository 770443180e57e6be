"""Viewpoint-aware demo augmentation: transition counts and labels on a demo with known keyframes."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ota_skill.agents.augment import (
    TERMINAL_REWARD,
    AugmentConfig,
    demo_rows,
    demo_weights,
    keyframe_pairs,
    plan_episode,
    plan_transitions,
)

# A demo with three waypoints: frame 0 initial; waypoint 0 sweeps over frames 1-4, the camera arrives
# at 5, the arm at 6; waypoint 1 needs no camera move (7, 8); waypoint 2 sweeps over 9-10 (11, 12).
STAGES = np.array([0, 1, 1, 1, 1, 1, 2, 1, 2, 1, 1, 1, 2])
KEYFRAMES = np.array([0, 0, 0, 0, 0, 1, 1, 1, 1, 0, 0, 1, 1], dtype=bool)
WAYPOINTS = np.array([-1, 0, 0, 0, 0, 0, 0, 1, 1, 2, 2, 2, 2])
CAMERAS = np.stack([np.array([0.6, 0.1 * i]) for i in range(13)]).astype(np.float32)
POSES = np.array([[0.1, 0.0, 0.2, 1, 0, 0, 0, 1], [0.1, 0.0, 0.1, 1, 0, 0, 0, 0],
                  [0.2, 0.1, 0.1, 1, 0, 0, 0, 0]], dtype=np.float32)


def plan(config: AugmentConfig, seed: int = 0):
    return plan_transitions(STAGES, KEYFRAMES, WAYPOINTS, CAMERAS, POSES, config, np.random.default_rng(seed))


def test_keyframe_pairs():
    pairs = keyframe_pairs(STAGES, KEYFRAMES, WAYPOINTS)
    assert [(p.pre, p.sweep, p.view, p.pose) for p in pairs] == [(0, (1, 2, 3, 4), 5, 6), (6, (), 7, 8),
                                                                  (8, (9, 10), 11, 12)]


@pytest.mark.parametrize("config, count", [
    # every frame: waypoint 0 starts at 0..5 with 5, 4, 3, 2, 1, 1 post-NBV views (16 chains of 3
    # transitions: waypoints 0, 1, 2); waypoint 1: 2 chains of 2; waypoint 2 starts at 8..11 with 3, 2, 1, 1
    # views (7 chains of 1)
    (AugmentConfig(every_n=1), 16 * 3 + 2 * 2 + 7),
    # every 2nd frame (pre always): waypoint 0 starts 0, 2, 4 -> 3 + 2 + 1 chains; waypoint 1 starts 6 -> 1;
    # waypoint 2 starts 8, 10 -> 2 + 1
    (AugmentConfig(every_n=2), 6 * 3 + 1 * 2 + 3),
    (AugmentConfig(enabled=False), 3),      # raw keyframe transitions T only: one chain from frame 0
    (AugmentConfig(sweeps=False), 3 + 2 + 1),  # fixed cameras: chains from the frames before each sweep
])
def test_transition_count(config, count):
    assert len(plan(config)) == count


def test_labels():
    config = AugmentConfig(every_n=1)
    transitions = plan(config)
    reach = config.roi_jitter * config.crop_half_extent
    for t in transitions:
        assert t.start <= t.view_frame < t.next_frame
        np.testing.assert_array_equal(t.view_label, CAMERAS[t.view_frame])
        np.testing.assert_array_equal(t.pose_label, POSES[t.waypoint])
        assert np.abs(t.roi_label - POSES[t.waypoint, :3]).max() <= reach
        assert t.terminal == (t.waypoint == 2) and t.reward == (TERMINAL_REWARD if t.waypoint == 2 else 0.0)
        assert t.next_frame == (6, 8, 12)[t.waypoint]
        assert t.next_view_frame == (7, 11, 12)[t.waypoint]
    # chains: each non-terminal transition is followed by the next waypoint's raw transition, whose ROI
    # label is this one's next crop centre; every chain ends in the terminal one
    for t, after in zip(transitions, transitions[1:] + [None]):
        if t.terminal:
            np.testing.assert_array_equal(t.next_roi, t.roi_label)
        else:
            assert (after.waypoint, after.start, after.view_frame) == ((1, 6, 7), (2, 8, 11))[t.waypoint]
            np.testing.assert_array_equal(t.next_roi, after.roi_label)
    assert transitions[-1].terminal
    assert sum(t.terminal for t in transitions) == 16 + 2 + 7  # one per chain
    # jitter is independent per transition and reproducible from the generator's seed
    assert len({tuple(t.roi_label) for t in transitions}) == len(transitions)
    assert all(np.array_equal(a.roi_label, b.roi_label) for a, b in zip(transitions, plan(config)))
    assert not np.array_equal(plan(config, seed=1)[0].roi_label, transitions[0].roi_label)


def test_the_nbv_imitates_the_demonstrators_view_decisions_only_and_balance_weighs_waypoints_alike():
    transitions = plan(AugmentConfig(every_n=1))
    pre, views = (0, 6, 8), (5, 7, 11)  # pre_j and k_v[j]: the synthetic cameras differ at every frame
    assert [t.demonstrated for t in transitions] == [(t.start, t.view_frame) == (pre[t.waypoint], views[t.waypoint])
                                                     for t in transitions]
    assert all(t.demonstrated for t in plan(AugmentConfig(enabled=False)))
    waypoint = torch.tensor([t.waypoint for t in transitions])
    nbv, nbp = demo_weights(transitions, True, False), demo_weights(transitions, False, False)
    assert torch.equal(nbp, torch.ones(len(transitions)))
    assert torch.equal(nbv > 0, torch.tensor([t.demonstrated for t in transitions]))
    assert nbv.mean() == pytest.approx(1.0) and len(set(nbv[nbv > 0].tolist())) == 1
    for views_only in (True, False):
        balanced = demo_weights(transitions, views_only, True)
        per_waypoint = torch.zeros(3).index_add_(0, waypoint, balanced)
        assert balanced.mean() == pytest.approx(1.0) and torch.allclose(per_waypoint, per_waypoint[0].expand(3))
        assert torch.equal(balanced > 0, nbv > 0 if views_only else nbp > 0)
    # unbalanced, the chains weigh the waypoints 16 : 18 : 25 rows (each earlier start repeats the later ones)
    assert torch.zeros(3).index_add_(0, waypoint, nbp).tolist() == [16.0, 18.0, 25.0]


def test_without_tails_each_distinct_transition_is_stored_once_and_cut_chains_bootstrap():
    released, once = plan(AugmentConfig(every_n=1)), plan(AugmentConfig(every_n=1, tails=False))
    key = [(t.waypoint, t.start, t.view_frame) for t in once]
    assert len(key) == len(set(key)) == 25 and set(key) == {(t.waypoint, t.start, t.view_frame) for t in released}
    assert key[:3] == [(0, 0, 5), (1, 6, 7), (2, 8, 11)]  # the raw chain, whole
    assert not any(t.cut for t in released) and not any(t.cut for t in once[:3])
    for t in once[3:]:  # every other start on its own: terminal at the last waypoint, else cut
        assert t.terminal == (t.waypoint == 2) and t.cut == (t.waypoint != 2)
        assert t.next_view_frame == (7, 11, 12)[t.waypoint]
        assert np.abs(t.next_roi - POSES[min(t.waypoint + 1, 2), :3]).max() <= 0.65 * AugmentConfig().crop_half_extent


def test_bad_layout_is_rejected():
    with pytest.raises(ValueError, match="waypoint 1"):
        keyframe_pairs(STAGES, np.where(np.arange(13) == 7, False, KEYFRAMES), WAYPOINTS)
    with pytest.raises(ValueError, match="every_n"):
        AugmentConfig(every_n=0)


@pytest.fixture(scope="module")
def press_switch_demo():
    from ota_skill.training.demo_replay import demo_episodes

    return demo_episodes("press_switch", 1)[0]


def test_demo_rows_of_a_recorded_demo(press_switch_demo):
    from ota_skill.agents.stack import Stack
    from ota_skill.training.config import resolve
    from ota_skill.training.demo_replay import augment_config

    cfg = resolve("ours", "smoke")
    stack = Stack(cfg)
    stack.build(training=True)
    transitions = plan_episode(press_switch_demo, augment_config(cfg), np.random.default_rng(0))
    rows, terminal, timeout = demo_rows(stack, press_switch_demo, transitions)
    t = len(transitions)
    assert rows["nbv_voxels"].shape == (t, 10, 16, 16, 16) and rows["nbp_next_voxels"].dtype == torch.float16
    assert terminal.sum() == sum(x.terminal for x in transitions) and not timeout.any()
    assert (rows["reward"] == torch.tensor([x.reward for x in transitions])).all()
    demonstrated = torch.tensor([x.demonstrated for x in transitions])
    assert 0 < demonstrated.sum() < t and torch.equal(rows["nbv_demo_weight"] > 0, demonstrated)
    assert torch.equal(rows["nbp_demo_weight"], torch.ones(t))
    # the NBP label decodes back to the demo pose within one voxel (0.3 m / 16) of the crop
    roi = torch.from_numpy(np.stack([x.roi_label for x in transitions]))
    views = torch.from_numpy(np.stack([press_switch_demo.frames[x.start].camera for x in transitions]))
    post = torch.from_numpy(np.stack([x.view_label for x in transitions]))
    index, bins, centre = stack.encode_roi(roi, post, views)
    assert torch.equal(index, rows["nbv_voxel_index"]) and torch.equal(bins, rows["nbv_head_bins"])
    pose = stack.nbp.decode(rows["nbp_voxel_index"], rows["nbp_head_bins"], centre, post)
    target = torch.from_numpy(np.stack([x.pose_label for x in transitions]))
    assert (pose[:, :3] - target[:, :3]).abs().max() <= 0.3 / 16
    assert (pose[:, 7] == target[:, 7]).all()
    # the crop is occupied somewhere, and the aux rewards are r_i (+0.02 / 0) plus r_e on the NBV side
    assert (rows["nbp_voxels"][:, 9].flatten(1).amax(-1) > 0).float().mean() > 0.5
    assert all(r == pytest.approx(0.0) or r == pytest.approx(0.02) for r in rows["nbp_aux_reward"].tolist())



def test_without_roi_label_jitter_the_depth0_label_is_the_waypoint_and_only_the_crop_moves(press_switch_demo):
    from dataclasses import replace

    from ota_skill.agents.stack import Stack
    from ota_skill.training.config import resolve
    from ota_skill.training.demo_replay import augment_config

    rows = {}
    for jitter in (True, False):
        cfg = replace(resolve("ours", "smoke"), roi_label_jitter=jitter)
        stack = Stack(cfg)
        stack.build(training=True)
        transitions = plan_episode(press_switch_demo, augment_config(cfg), np.random.default_rng(0))
        rows[jitter] = demo_rows(stack, press_switch_demo, transitions)[0]
    views = torch.from_numpy(np.stack([press_switch_demo.frames[x.start].camera for x in transitions]))
    post = torch.from_numpy(np.stack([x.view_label for x in transitions]))
    truth = torch.from_numpy(np.stack([x.pose_label[:3] for x in transitions]))
    index, bins, _ = stack.encode_roi(truth, post, views)
    assert torch.equal(rows[False]["nbv_voxel_index"], index) and torch.equal(rows[False]["nbv_head_bins"], bins)
    assert not torch.equal(rows[True]["nbv_voxel_index"], index)  # the jittered labels leave the waypoint's voxel
    for key in ("nbp_voxels", "nbp_voxel_index", "nbp_head_bins"):  # the crops and their labels are the same
        assert torch.equal(rows[True][key], rows[False][key]), key


# Two waypoints with motion frames: waypoint 0 sweeps over 1-2, the camera arrives at 3, the arm moves
# through 4 and 5 and arrives at 6; waypoint 1 needs no camera move (7), the arm passes 8 and arrives at 9.
M_STAGES = np.array([0, 1, 1, 1, 3, 3, 2, 1, 3, 2])
M_KEYFRAMES = np.array([0, 0, 0, 1, 0, 0, 1, 1, 0, 1], dtype=bool)
M_WAYPOINTS = np.array([-1, 0, 0, 0, 0, 0, 0, 1, 1, 1])
M_CAMERAS = np.stack([np.array([0.6, 0.1 * i]) for i in range(10)]).astype(np.float32)


def motion_plan(config: AugmentConfig):
    return plan_transitions(M_STAGES, M_KEYFRAMES, M_WAYPOINTS, M_CAMERAS, POSES[:2], config, np.random.default_rng(0))


def test_motion_frames_belong_to_their_waypoint():
    pairs = keyframe_pairs(M_STAGES, M_KEYFRAMES, M_WAYPOINTS)
    assert [(p.pre, p.sweep, p.view, p.motion, p.pose) for p in pairs] == [(0, (1, 2), 3, (4, 5), 6),
                                                                           (6, (), 7, (8,), 9)]
    stages = M_STAGES.copy()
    stages[2] = 3  # a motion frame before the camera arrived
    with pytest.raises(ValueError, match="motion frames"):
        keyframe_pairs(stages, M_KEYFRAMES, M_WAYPOINTS)


@pytest.mark.parametrize("config, count", [
    # active: waypoint 0 starts 0..3 with 3, 2, 1, 1 views (7 chains of 2) + motion starts 4, 5 (2 chains of 2);
    # waypoint 1 starts 6, 7 (2 chains of 1) + motion start 8 (1 chain of 1)
    (AugmentConfig(every_n=1), 7 * 2 + 2 * 2 + 2 + 1),
    # fixed cameras: the chains from 0 and 6, plus every motion start
    (AugmentConfig(sweeps=False), 2 + 2 * 2 + 1 + 1),
    (AugmentConfig(enabled=False), 2),  # raw transitions only
])
def test_motion_frames_are_start_states_towards_the_next_keyframe(config, count):
    transitions = motion_plan(config)
    assert len(transitions) == count
    motion = [t for t in transitions if M_STAGES[t.start] == 3]
    assert len(motion) == (3 if config.enabled else 0)  # the first transition of each motion chain
    for t in motion:
        assert t.view_frame == t.start  # the camera stays where it is
        assert not t.demonstrated  # staying mid-motion is no viewpoint decision of the demonstrator
        np.testing.assert_array_equal(t.view_label, M_CAMERAS[t.start])
        assert t.next_frame == (6 if t.waypoint == 0 else 9)
        assert t.waypoint == M_WAYPOINTS[t.start]


def test_scene_shift_moves_each_augmented_chain_as_one_and_never_the_raw_transitions():
    released, moved = plan(AugmentConfig(every_n=1)), plan(AugmentConfig(every_n=1, shift=0.05))
    assert not any(t.shift.any() for t in released) and len(moved) == len(released)
    assert not any(t.shift.any() for t in plan(AugmentConfig(enabled=False, shift=0.05)))
    chains, chain = [], []
    for t in moved:  # every chain ends in its terminal row
        chain.append(tuple(t.shift))
        if t.terminal:
            chains.append(chain)
            chain = []
    assert all(len(set(c)) == 1 for c in chains) and len({c[0] for c in chains}) == len(chains)
    assert max(np.abs(t.shift).max() for t in moved) <= 0.05
    with pytest.raises(ValueError, match="shift"):
        AugmentConfig(shift=0.2)


def test_shifted_rows_show_the_scene_moved_and_their_labels_moved_with_it(press_switch_demo):
    from dataclasses import replace

    from ota_skill.agents.stack import Stack
    from ota_skill.training.config import resolve

    cfg = resolve("ours_no_align", "smoke")  # world-aligned grids: a move of one depth-0 voxel is a roll by one
    stack = Stack(cfg)
    stack.build(training=True)
    raw = plan_episode(press_switch_demo, AugmentConfig(enabled=False), np.random.default_rng(0))
    voxel = 1.0 / stack.nbv.layer_config.voxel_size
    step = np.array([voxel, 0.0, 0.0], dtype=np.float32)
    rows, shifted = (demo_rows(stack, press_switch_demo, [replace(t, shift=s * step) for t in raw])[0] for s in (0, 1))
    occupied = rows["nbv_voxels"][:, 9].float() > 0
    moved = shifted["nbv_voxels"][:, 9].float() > 0
    inner = (slice(None), slice(1, -1))
    assert occupied.any() and (moved[inner] == occupied.roll(1, dims=1)[inner]).float().mean() > 0.99
    assert torch.equal(shifted["nbv_voxel_index"][:, 0], rows["nbv_voxel_index"][:, 0] + 1)
    assert torch.equal(shifted["nbv_voxel_index"][:, 1:], rows["nbv_voxel_index"][:, 1:])
    position = slice(3, 6)
    torch.testing.assert_close(shifted["nbv_proprio"][:, position] - rows["nbv_proprio"][:, position],
                               torch.from_numpy(step).expand(len(raw), 3))
    for key in ("nbp_voxel_index", "nbp_head_bins", "nbv_head_bins"):  # the crop moved with its ROI
        assert torch.equal(shifted[key], rows[key]), key
    with pytest.raises(ValueError, match="demo_shift"):
        replace(cfg, demo_shift=0.3)
