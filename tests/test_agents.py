"""Known-answer tests of the Q-attention agents: heads, discretisation round trips, TD target, PER, checkpoints."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import torch
from safetensors import safe_open
from scipy.spatial.transform import Rotation

from ota_skill.agents import losses
from ota_skill.agents.discretise import (
    bins_to_viewpoint,
    discrete_euler_to_quaternion,
    normalise_viewpoint,
    quaternion_to_discrete_euler,
    viewpoint_to_bins,
)
from ota_skill.agents.nbp import NBPAgent, NBPConfig
from ota_skill.agents.nbv import NBVAgent, NBVConfig
from ota_skill.agents.network import QAttentionNet
from ota_skill.agents.qattention import TASK_REWARD, QAttentionConfig, QAttentionLayer, aligned_inputs
from ota_skill.agents.replay import PrioritizedReplayBuffer, ReplayElement
from ota_skill.sim.viewpoints import PAPER_GRID

SCENE_BOUNDS = (-0.5, -0.5, -0.15, 0.5, 0.5, 0.85)
SMALL = QAttentionConfig(width=16, latent=8)


def make_nbv(align: bool = True) -> NBVAgent:
    agent = NBVAgent(NBVConfig(scene_bounds=SCENE_BOUNDS, align=align, layer=SMALL))
    agent.build(training=True)
    return agent


def make_nbp(align: bool = True) -> NBPAgent:
    agent = NBPAgent(NBPConfig(align=align, layer=SMALL))
    agent.build(training=True)
    return agent


def views(n: int, gen: torch.Generator) -> torch.Tensor:
    """Random on-grid world viewpoints (n, 2)."""
    t = torch.randint(0, PAPER_GRID.num_theta, (n,), generator=gen)
    p = torch.randint(0, PAPER_GRID.num_phi, (n,), generator=gen)
    return PAPER_GRID.angles(t, p)


def observation(n: int, gen: torch.Generator) -> dict[str, torch.Tensor]:
    """A random batched observation as the trainer passes it to NBV / NBP."""
    quat = torch.nn.functional.normalize(torch.randn(n, 4, generator=gen), dim=-1)
    proprio = torch.cat([torch.rand(n, 3, generator=gen), torch.rand(n, 3, generator=gen) - 0.5, quat,
                         torch.rand(n, 2, generator=gen)], dim=-1)
    return {"points": torch.rand(n, 400, 3, generator=gen) - 0.5,
            "rgb": torch.randint(0, 256, (n, 400, 3), generator=gen),
            "valid": torch.ones(n, 400, dtype=torch.bool), "proprio": proprio, "view": views(n, gen),
            "roi": torch.rand(n, 3, generator=gen) * 0.4 - 0.2}


def test_heads_shapes_at_width_16():
    gen = torch.Generator().manual_seed(0)
    obs = observation(3, gen)
    nbv, nbp = make_nbv(), make_nbp()
    assert nbv.layer_config.head_bins == (11, 55) and nbp.layer_config.head_bins == (72, 72, 72, 2)
    for agent, action_dim, heads in ((nbv, 2, 2), (nbp, 8, 4)):
        rows = agent.act(obs)
        keys = agent.layer_config.keys
        elements = rows.replay_elements
        q_map, head_q = agent.layer.online(elements[keys.voxels].float(), elements[keys.proprio])
        assert q_map.shape == (3, 16, 16, 16) and head_q.shape == (3, sum(agent.layer_config.head_bins))
        assert rows.action.shape == (3, action_dim)
        assert rows.replay_elements[keys.head_bins].shape == (3, heads)
    PAPER_GRID.validate(nbv.act(obs).action)


def test_network_is_released_shape_and_initialisation():
    # As C2FARM's Qattention3DNet: zero biases, 32-channel inception bottleneck, replicate padding, so
    # a uniform grid gives a uniform Q-map (zero padding would make the border voxels differ).
    torch.manual_seed(0)
    net = QAttentionNet(head_dim=218, width=16).requires_grad_(False)
    assert all(not b.any() for n, b in net.named_parameters() if n.endswith("bias"))
    assert net.down0.b5[0][0].in_channels == 32 and net.down0.b5[1][0].out_channels == 4
    q_map, head = net(torch.full((2, 10, 16, 16, 16), 0.3), torch.full((2, 12), 0.1))
    assert q_map.shape == (2, 16, 16, 16) and head.shape == (2, 218)
    assert float(q_map.abs().max()) > 0 and torch.allclose(q_map, q_map[:, :1, :1, :1].expand_as(q_map), atol=1e-6)


@pytest.mark.parametrize("align", [True, False])
def test_nbv_roi_and_viewpoint_round_trip(align: bool):
    gen = torch.Generator().manual_seed(1)
    nbv, n = make_nbv(align), 64
    view = views(n, gen)
    index = torch.randint(0, 16, (n, 3), generator=gen)
    phi_now = torch.round((torch.rad2deg(view[:, 1]) + 135) / 5).long() if align else torch.full((n,), 27)
    phi_bins = torch.stack([torch.randint(max(0, 27 - int(k)), min(55, 82 - int(k)), (1,), generator=gen)[0]
                            for k in phi_now])
    bins = torch.stack([torch.randint(0, 11, (n,), generator=gen), phi_bins], dim=-1)
    roi, goal = nbv.decode(index, bins, view)
    PAPER_GRID.validate(goal)
    back_index, back_bins = nbv.encode(roi, goal, view)
    assert torch.equal(back_index, index) and torch.equal(back_bins, bins)


def test_alignment_known_case():
    nbv = make_nbv()
    view = torch.tensor([[math.radians(30), math.radians(90)]])
    roi, goal = nbv.decode(torch.tensor([[15, 8, 0]]), torch.tensor([[0, 27 + 6]]), view)
    # Aligned +x (voxel 15 of the 1 m grid: x = 0.46875) is world +y when the camera sits at phi = 90 deg.
    assert torch.allclose(roi, torch.tensor([[-0.03125, 0.46875, -0.15 + 0.03125]]), atol=1e-5)
    assert torch.allclose(goal, torch.tensor([[math.radians(10), math.radians(120)]]), atol=1e-6)
    proprio = torch.tensor([[1.0, 0.04, 0.04, 0.0, 0.3, 0.1, 1.0, 0.0, 0.0, 0.0, 0.4, 0.5]])
    point = torch.tensor([[[0.05, 0.3, 0.12]]])
    voxels, aligned = aligned_inputs(point, torch.zeros(1, 1, 3), torch.ones(1, 1, dtype=torch.bool), proprio,
                                     nbv.bounds(1), torch.zeros(1, 3), view[:, 1])
    assert torch.allclose(aligned[0, 3:6], torch.tensor([0.3, 0.0, 0.1]), atol=1e-6)  # world +y -> aligned +x
    c = math.sqrt(0.5)
    assert torch.allclose(aligned[0, 6:10], torch.tensor([c, 0.0, 0.0, -c]), atol=1e-6)  # Rz(-90 deg)
    assert voxels[0, 9].nonzero().tolist() == [[12, 7, 4]]  # aligned (0.3, -0.05, 0.12): (0.8, 0.45, 0.27) * 16


@pytest.mark.parametrize("align", [True, False])
def test_nbp_pose_round_trip(align: bool):
    gen = torch.Generator().manual_seed(2)
    nbp, n = make_nbp(align), 64
    view, roi = views(n, gen), torch.rand(n, 3, generator=gen) - 0.5
    index = torch.randint(0, 16, (n, 3), generator=gen)
    rot = torch.stack([torch.randint(0, 72, (n,), generator=gen), torch.randint(19, 54, (n,), generator=gen),
                       torch.randint(0, 72, (n,), generator=gen)], dim=-1)
    bins = torch.cat([rot, torch.randint(0, 2, (n, 1), generator=gen)], dim=-1)
    action = nbp.decode(index, bins, roi, view)
    assert action.shape == (n, 8) and (action[:, 3] >= 0).all()
    assert torch.allclose(action[:, 3:7].norm(dim=-1), torch.ones(n), atol=1e-5)
    back_index, back_bins = nbp.encode(action, roi, view)
    assert torch.equal(back_index, index) and torch.equal(back_bins, bins)


def test_rotation_bins_match_released_convention():
    gen = torch.Generator().manual_seed(3)
    quat = torch.nn.functional.normalize(torch.randn(200, 4, generator=gen), dim=-1)
    euler = Rotation.from_quat(quat[:, [1, 2, 3, 0]].numpy()).as_euler("xyz", degrees=True)
    keep = np.abs(euler[:, 1]) < 80
    expected = np.round((euler + 180) / 5).astype(int) % 72
    bins = quaternion_to_discrete_euler(quat)
    assert np.array_equal(bins.numpy()[keep], expected[keep])
    assert torch.equal(bins, quaternion_to_discrete_euler(-quat))
    almost = Rotation.from_euler("xyz", [179.0, 0, 0], degrees=True).as_quat()[[3, 0, 1, 2]]
    wrapped = torch.tensor([[0, 36, 36]])  # x = 179 deg -> bin 72 -> wraps to bin 0 (-180 deg)
    assert torch.equal(quaternion_to_discrete_euler(torch.from_numpy(almost[None])), wrapped)
    assert torch.equal(quaternion_to_discrete_euler(discrete_euler_to_quaternion(wrapped)), wrapped)


def test_gimbal_locked_rotations_get_one_label_as_scipy():
    # horizontal grasps (pitch -90 or +90 deg) at several yaws, in float32 with the noise of the pipeline
    gen = torch.Generator().manual_seed(5)
    for pitch in (-90.0, 90.0):
        for yaw in (-170.0, -40.0, 0.0, 25.0, 130.0):
            r = Rotation.from_euler("xyz", [0.0, pitch, yaw], degrees=True)
            quat = torch.tensor(r.as_quat()[[3, 0, 1, 2]], dtype=torch.float32)[None]
            noisy = quat + 1e-7 * torch.randn(8, 4, generator=gen)
            bins = quaternion_to_discrete_euler(noisy)
            assert (bins == bins[0]).all(), f"pitch {pitch} yaw {yaw}: one rotation, labels {bins.tolist()}"
            expected = np.round((r.as_euler("xyz", degrees=True) + 180) / 5).astype(int) % 72  # scipy: z = 0
            assert bins[0].tolist() == expected.tolist() and bins[0, 2] == 36
            assert torch.equal(quaternion_to_discrete_euler(discrete_euler_to_quaternion(bins[:1])), bins[:1])


def test_viewpoint_bins_are_relative_and_clipped():
    current = torch.tensor([math.radians(100.0)])
    bins = viewpoint_to_bins(torch.tensor([[math.radians(20.0), math.radians(-40.0)]]), current, PAPER_GRID)
    assert bins.tolist() == [[2, 0]]  # -140 deg relative is clamped to the grid's -135
    world = bins_to_viewpoint(torch.tensor([[2, 54]]), current, PAPER_GRID)
    assert torch.allclose(world, torch.deg2rad(torch.tensor([[20.0, 135.0]])))  # 100 + 135 clipped to 135
    assert torch.allclose(normalise_viewpoint(world, PAPER_GRID), torch.tensor([[0.2, 1.0]]))


def test_bellman_target_hand_made():
    q_online = torch.zeros(2, 2, 2, 2)
    q_online[0, 1, 0, 1], q_online[1, 0, 1, 1] = 5.0, 5.0
    q_target = torch.arange(16.0).reshape(2, 2, 2, 2) / 4.0  # sample 0 at (1,0,1): 5/4; sample 1 at (0,1,1): 11/4
    head_bins = (2, 3)
    h_online = torch.tensor([[0.0, 1.0, 0.0, 0.0, 9.0], [1.0, 0.0, 9.0, 0.0, 0.0]])
    h_target = torch.tensor([[7.0, 4.0, 1.0, 1.0, 0.5], [3.0, 0.0, 2.0, 8.0, 8.0]])
    v = losses.double_q_next_value(q_online, h_online, q_target, h_target, head_bins)
    assert torch.allclose(v, torch.tensor([(1.25 + 4.0 + 0.5) / 3, (2.75 + 3.0 + 2.0) / 3]))
    target = losses.bellman_target(torch.tensor([0.5, -9.0]), torch.tensor([0.0, 0.0]), v, gamma=0.9)
    assert torch.allclose(target, torch.tensor([0.5 + 0.9 * 5.75 / 3, 0.0]))  # the second is clamped at 0
    assert losses.bellman_target(torch.tensor([1.0]), torch.tensor([1.0]), torch.tensor([7.0]), 0.9).item() == 1.0
    chosen = losses.chosen_q(q_target, h_target, torch.tensor([[0, 0, 0], [1, 1, 1]]), torch.tensor([[0, 2], [1, 0]]),
                             head_bins)
    assert chosen.tolist() == [[0.0, 7.0, 0.5], [3.75, 0.0, 2.0]]
    errors = losses.td_errors(chosen, torch.tensor([0.5, 2.0]))
    assert torch.allclose(errors, torch.tensor([[0.125, 6.0, 0.0], [1.25, 1.5, 0.0]]))
    prio = losses.td_priorities(errors.mean(-1))
    assert torch.allclose(prio, torch.tensor([1.0, math.sqrt(2.75 / 6.125)]), atol=1e-6)


def test_large_margin_hand_made():
    q = torch.zeros(2, 2, 2, 2)
    q[0, 1, 0, 1] = 1.0  # sample 0: the demo voxel leads by 1.0 > margin; sample 1: another voxel leads by 0.3
    q[1, 0, 0, 0], q[1, 1, 1, 1] = 0.3, 0.0
    heads = torch.tensor([[0.0, 2.0], [0.5, 0.0]])
    index, bins = torch.tensor([[1, 0, 1], [1, 1, 1]]), torch.tensor([[1], [1]])
    loss = losses.large_margin(q, heads, index, bins, (2,), margin=0.8)
    # sample 0: max(1.0, 0 + 0.8) - 1.0 = 0, head max(2.0, 0.8) - 2.0 = 0; sample 1: 0.3 + 0.8 - 0, 0.5 + 0.8 - 0
    assert torch.allclose(loss, torch.tensor([0.0, (1.1 + 1.3) / 2]))


def elements() -> list[ReplayElement]:
    return [ReplayElement("x", (2,), np.float32), ReplayElement("k", (), np.int64)]


def fill(buffer: PrioritizedReplayBuffer, n: int) -> np.ndarray:
    return buffer.add({"x": np.zeros((n, 2)), "k": np.arange(n)}, np.zeros(n, bool), np.zeros(n, bool))


def test_per_sampling_is_proportional_to_priority():
    buffer = PrioritizedReplayBuffer(elements(), capacity=8, alpha=0.5, beta=1.0, rng=np.random.default_rng(0))
    fill(buffer, 8)
    buffer.update_priorities(np.arange(8), np.arange(1, 9) ** 2)  # stored p^alpha = 1..8
    counts = np.zeros(8)
    for _ in range(300):
        batch = buffer.sample(64)
        counts += np.bincount(batch["k"].numpy(), minlength=8)
    expected = np.arange(1, 9) / 36
    assert np.abs(counts / counts.sum() - expected).max() < 0.01  # uniform (0.125) misses by up to 0.097
    probs = batch["probabilities"].numpy()
    assert np.allclose(probs, (batch["k"].numpy() + 1) / 36)
    w = 1 / np.sqrt(probs)
    assert np.allclose(batch["weights"].numpy(), w / w.max(), atol=1e-5)


def test_new_transitions_get_max_priority_and_flags_stay_apart():
    buffer = PrioritizedReplayBuffer(elements(), capacity=4, alpha=1.0, rng=np.random.default_rng(0))
    assert np.allclose(buffer.tree.get(fill(buffer, 3)), 1.0)
    buffer.update_priorities(np.array([0, 1]), np.array([5.0, 0.2]))
    slots = buffer.add({"x": np.ones((2, 2)), "k": np.array([7, 8])}, np.array([True, False]), np.array([False, True]))
    assert slots.tolist() == [3, 0] and len(buffer) == 4  # wrapped onto slot 0
    assert np.allclose(buffer.tree.get(np.arange(4)), [5.0, 0.2, 1.0, 5.0])
    assert buffer.storage["terminal"][3] and not buffer.storage["timeout"][3]
    assert buffer.storage["timeout"][0] and not buffer.storage["terminal"][0]
    with pytest.raises(ValueError):
        PrioritizedReplayBuffer([ReplayElement("terminal", (), np.bool_)], capacity=2)


def layer_batch(layer: QAttentionLayer, n: int, gen: torch.Generator) -> dict[str, torch.Tensor]:
    """A PER sample of random transitions for one layer."""
    specs = [TASK_REWARD, *layer.replay_elements()]
    buffer = PrioritizedReplayBuffer(specs, capacity=16, rng=np.random.default_rng(0))
    rows = {}
    for e in specs:
        if np.issubdtype(e.dtype, np.integer):
            high = 16 if e.name.endswith("voxel_index") else min(layer.config.head_bins)
            rows[e.name] = torch.randint(0, high, (n, *e.shape), generator=gen)
        else:
            rows[e.name] = torch.rand(n, *e.shape, generator=gen)
    buffer.add(rows, torch.zeros(n, dtype=torch.bool), torch.zeros(n, dtype=torch.bool))
    return buffer.sample(n)


def test_update_changes_weights_and_returns_finite_losses():
    gen = torch.Generator().manual_seed(4)
    nbp = make_nbp()
    batch = layer_batch(nbp.layer, 4, gen)
    before = [p.detach().clone() for p in nbp.layer.online.parameters()]
    target_before = [p.detach().clone() for p in nbp.layer.target.parameters()]
    logs = nbp.update(0, batch)
    assert all(k.startswith(("losses/nbp/", "train/nbp/")) for k in logs) and "losses/nbp/bellman_gripper" in logs
    assert all(math.isfinite(v) for v in logs.values())
    assert any(not torch.equal(a, b) for a, b in zip(before, nbp.layer.online.parameters()))
    assert any(not torch.equal(a, b) for a, b in zip(target_before, nbp.layer.target.parameters()))
    assert nbp.priorities.shape == (4,) and nbp.priorities.max().item() == pytest.approx(1.0)


def test_save_load_round_trip_via_safetensors(tmp_path):
    gen = torch.Generator().manual_seed(5)
    nbv = make_nbv()
    nbv.update(0, layer_batch(nbv.layer, 2, gen))
    path = tmp_path / "nbv.safetensors"
    nbv.save(path)
    with safe_open(str(path), framework="pt") as f:
        assert '"width": 16' in f.metadata()["config"]
        assert any(k.startswith("adam.") for k in f.keys()) and any(k.startswith("target.") for k in f.keys())
    other = make_nbv()
    other.load(path)
    mine, theirs = nbv.layer.state_dict(), other.layer.state_dict()
    assert mine.keys() == theirs.keys() and all(torch.equal(mine[k], theirs[k]) for k in mine)
    obs = observation(2, gen)
    assert torch.equal(nbv.act(obs).action, other.act(obs).action)
    narrow = NBVAgent(NBVConfig(scene_bounds=SCENE_BOUNDS, layer=QAttentionConfig(width=8, latent=8)))
    narrow.build(training=False)
    with pytest.raises(ValueError, match="width"):
        narrow.load(path)


def _blob_batch(n: int, generator: torch.Generator) -> dict[str, torch.Tensor]:
    """Terminal, rewarded NBP transitions whose target voxel sits on top of a random 3^3 occupied blob."""
    s = 16
    centre = torch.randint(2, s - 2, (n, 3), generator=generator)
    voxels = torch.zeros(n, 10, s, s, s)
    for i, (x, y, z) in enumerate(centre.tolist()):
        voxels[i, :, x - 1:x + 2, y - 1:y + 2, z - 1:z + 2] = 1.0
    label = centre + torch.tensor([0, 0, 1])
    return {"nbp_voxels": voxels, "nbp_proprio": torch.zeros(n, 12), "nbp_voxel_index": label,
            "nbp_head_bins": torch.tensor([[0, 36, 50, 1]]).repeat(n, 1), "nbp_aux_reward": torch.zeros(n),
            "nbp_next_voxels": voxels, "nbp_next_proprio": torch.zeros(n, 12),
            TASK_REWARD.name: torch.full((n,), 100.0), "terminal": torch.ones(n, dtype=torch.bool)}


@pytest.mark.parametrize("term", ["margin_lambda", "ce_lambda"])
@pytest.mark.parametrize("demo", [0.0, 1.0])
def test_supervised_terms_read_demo_rows_only(demo: float, term: str):
    cfg = QAttentionConfig(name="nbp", head_bins=(72, 72, 72, 2), head_names=("rot_x", "rot_y", "rot_z", "gripper"),
                           width=8, latent=4)
    weights = {}
    for weight in (0.0, 1.0):
        torch.manual_seed(0)
        layer = QAttentionLayer(replace(cfg, **{term: weight}), "cpu", training=True)
        batch = layer_batch(layer, 4, torch.Generator().manual_seed(1))
        layer.update({**batch, cfg.keys.demo_weight: torch.full((4,), demo)})
        weights[weight] = [p.detach().clone() for p in layer.online.parameters()]
    same = all(torch.equal(a, b) for a, b in zip(weights[0.0], weights[1.0]))
    assert same == (demo == 0.0)


def test_cross_entropy_beside_td_fits_demo_actions_the_td_loss_alone_does_not():
    # Demo rows whose action is one fixed voxel and bins, with zero reward and no bootstrap: TD alone has nothing to
    # pull the demo action above the rest; the cross-entropy term makes it the greedy action within 60 updates.
    cfg = QAttentionConfig(name="nbp", head_bins=(72, 72, 72, 2), head_names=("rot_x", "rot_y", "rot_z", "gripper"),
                           width=8, latent=4, lr=2e-3)
    greedy = {}
    for weight in (0.0, 1.0):
        torch.manual_seed(0)
        layer = QAttentionLayer(replace(cfg, ce_lambda=weight), "cpu", training=True)
        batch = _blob_batch(8, torch.Generator().manual_seed(2))
        batch.update({TASK_REWARD.name: torch.zeros(8), "nbp_demo_weight": torch.ones(8)})
        for _ in range(60):
            layer.update(batch)
        with torch.no_grad():
            q_map, head_q = layer.online(batch["nbp_voxels"], batch["nbp_proprio"])
        hits = (losses.argmax_voxel(q_map) == batch["nbp_voxel_index"]).all(-1)
        bins = losses.argmax_heads(head_q, cfg.head_bins) == batch["nbp_head_bins"]
        greedy[weight] = float(hits.float().mean()), float(bins.float().mean())
    assert greedy[1.0] == (1.0, 1.0) and greedy[0.0][1] < 0.5


def test_voxel_head_reads_the_chosen_voxel_and_fits_a_rotation_the_pooled_features_cannot_tell():
    # Every grid holds the same two objects, a cube and a bar; half the rows act on the cube with rotation bin 10,
    # half on the bar with bin 50. The pooled features are the same for all rows, so a global head gets at most half
    # the bins right; a head that also reads the features at the row's voxel tells the shapes apart.
    torch.manual_seed(0)
    net = QAttentionNet(head_dim=8, width=8, latent=4, voxel_head=True).requires_grad_(False)
    voxels, proprio = torch.rand(2, 10, 16, 16, 16), torch.zeros(2, 12)
    q_map, head = net(voxels, proprio)
    assert torch.equal(head, net(voxels, proprio, losses.argmax_voxel(q_map))[1])
    assert not torch.allclose(head, net(voxels, proprio, (losses.argmax_voxel(q_map) + 3) % 16)[1])
    n, s = 8, 16
    grid = torch.zeros(n, 10, s, s, s)
    grid[:, :, 3:6, 3:6, 3:6] = grid[:, :, 11, 11, 6:13] = 1.0
    index = torch.tensor([[4, 4, 6], [11, 11, 13]]).repeat(n // 2, 1)
    bins = torch.tensor([[10, 36, 36, 1], [50, 36, 36, 1]]).repeat(n // 2, 1)
    batch = {"nbp_voxels": grid, "nbp_proprio": torch.zeros(n, 12), "nbp_voxel_index": index, "nbp_head_bins": bins,
             "nbp_aux_reward": torch.zeros(n), "nbp_next_voxels": grid, "nbp_next_proprio": torch.zeros(n, 12),
             "nbp_demo_weight": torch.ones(n), TASK_REWARD.name: torch.zeros(n),
             "terminal": torch.ones(n, dtype=torch.bool)}
    right = {}
    for voxel_head in (False, True):
        torch.manual_seed(0)
        layer = QAttentionLayer(QAttentionConfig(name="nbp", head_bins=(72, 72, 72, 2), head_names=(
            "rot_x", "rot_y", "rot_z", "gripper"), width=8, latent=4, lr=2e-3, ce_lambda=1.0, voxel_head=voxel_head),
            "cpu", training=True)
        for _ in range(80):
            layer.update(batch)
        with torch.no_grad():
            _, head_q = layer.online(grid, batch["nbp_proprio"], index)
        right[voxel_head] = float((losses.argmax_heads(head_q, (72, 72, 72, 2))[:, 0] == bins[:, 0]).float().mean())
    assert right[True] == 1.0 and right[False] <= 0.5


def test_q_attention_layer_learns_to_localise_a_target_from_the_voxels():
    # The released loss (Huber TD, L1 Q penalty 1.0, clip 0.01, Adam 5e-4) at the CPU width: the
    # greedy voxel follows the object. Measured: within one voxel on 100% of 64 held-out grids after 100 updates.
    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(0)
    cfg = QAttentionConfig(name="nbp", head_bins=(72, 72, 72, 2), head_names=("rot_x", "rot_y", "rot_z", "gripper"),
                           width=8, latent=8)
    layer = QAttentionLayer(cfg, "cpu", training=True)
    held_out = _blob_batch(64, gen)
    with torch.no_grad():
        before = losses.argmax_voxel(layer.online(held_out["nbp_voxels"], held_out["nbp_proprio"])[0])
    for _ in range(100):
        layer.update(_blob_batch(8, gen))
    with torch.no_grad():
        after = losses.argmax_voxel(layer.online(held_out["nbp_voxels"], held_out["nbp_proprio"])[0])
    def within(index):
        return ((index - held_out["nbp_voxel_index"]).abs() <= 1).all(-1).float().mean()

    assert within(before) < 0.1 and within(after) > 0.8


def test_lr_schedules_known_answers():
    from ota_skill.agents.schedule import lr_factor
    assert [lr_factor("constant", s, 100) for s in (0, 50, 99)] == [1.0, 1.0, 1.0]
    assert [lr_factor("cosine", s, 110, warmup=10) for s in (0, 4, 9)] == pytest.approx([0.1, 0.5, 1.0])
    assert lr_factor("cosine", 10, 110, warmup=10) == pytest.approx(1.0)
    assert lr_factor("cosine", 60, 110, warmup=10) == pytest.approx(0.5)
    assert lr_factor("cosine", 109, 110, warmup=10) == pytest.approx(0.001, abs=1e-3)
    with pytest.raises(ValueError, match="schedule"):
        lr_factor("linear", 0, 10)


def test_the_largest_component_sign_keeps_nearly_equal_rotations_together():
    from ota_skill.agents.discretise import signed_quaternion
    # a tool pointing down, turned by +-1 deg about x: w changes sign, so w >= 0 sends them to opposite corners
    down = torch.tensor([[0.0087, -1.0, 0.008, 0.028], [-0.0087, -1.0, 0.008, 0.028]])
    by_w, by_largest = signed_quaternion(down, "w"), signed_quaternion(down, "largest")
    assert (by_w[0] - by_w[1]).norm() > 1.9 and (by_largest[0] - by_largest[1]).norm() < 0.02
    assert torch.allclose(by_largest.abs(), (down / down.norm(dim=-1, keepdim=True)).abs())
    with pytest.raises(ValueError, match="sign rule"):
        signed_quaternion(down, "xyz")
