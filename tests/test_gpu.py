"""Batched GPU simulation (physx_cuda, num_envs > 1). Skipped without CUDA (see conftest)."""

import pytest
import torch

import ota_skill.tasks as tasks
from ota_skill.sim import Phase

N = 4


@pytest.fixture(scope="module", params=["open_drawer", "press_switch"])
def gpu_env(request):
    render = "gpu" if torch.cuda.is_available() else "none"
    env = tasks.make(request.param, num_envs=N, sim_backend="physx_cuda", render_backend=render,
                     obs_mode="state_dict")
    yield env
    env.close()


@pytest.mark.gpu
def test_batched_observe_and_act_keep_the_env_axis(gpu_env):
    obs, _ = gpu_env.reset(seed=list(range(N)))
    assert obs["extra"]["tcp_pose"].shape == (N, 7)
    views = torch.deg2rad(torch.tensor([[20.0 + 10 * i, -90.0 + 45 * i] for i in range(N)]))
    obs, r, term, trunc, info = gpu_env.step({"view": views})
    assert torch.allclose(obs["extra"]["camera"].cpu(), views, atol=1e-4)
    mount = gpu_env.unwrapped.camera_mount.pose.p.cpu()
    assert torch.allclose(mount, gpu_env.unwrapped.grid.position(views), atol=1e-3)
    tcp = gpu_env.unwrapped.agent.tcp.pose.raw_pose.clone()
    tcp[:, 2] += 0.05
    obs, r, term, trunc, info = gpu_env.step({"pose": torch.cat([tcp, torch.ones(N, 1, device=tcp.device)], -1)})
    assert info["execution_status"].shape == (N,) and r.shape == (N,)
    assert int(info["phase"][0]) == Phase.OBSERVE


@pytest.mark.gpu
def test_scripted_demo_runs_batched(gpu_env):
    gpu_env.reset(seed=list(range(N)))
    base = gpu_env.unwrapped
    for kf in base.demo_keyframes():
        gpu_env.step({"view": kf.view})
        _, _, _, _, info = gpu_env.step({"pose": torch.cat([kf.pose, kf.gripper_open[:, None]], -1)})
    assert info["success"].float().mean() >= 0.5


@pytest.mark.gpu
def test_partial_reset_touches_only_the_reset_envs(gpu_env):
    gpu_env.reset(seed=list(range(N)))
    base = gpu_env.unwrapped
    views = torch.deg2rad(torch.tensor([[50.0, 100.0]] * N))
    gpu_env.step({"view": views})
    tcp = base.agent.tcp.pose.raw_pose.clone()
    gpu_env.step({"pose": torch.cat([tcp, torch.ones(N, 1, device=tcp.device)], -1)})
    before = base.viewpoint.clone()
    gpu_env.reset(options=dict(env_idx=torch.tensor([1, 3])))
    after = base.viewpoint
    assert torch.allclose(after[[0, 2]], before[[0, 2]])
    assert torch.allclose(after[[1, 3]].cpu(), base.grid.initial(2), atol=1e-5)
    assert base.elapsed_steps[[0, 2]].tolist() == [1, 1] and base.elapsed_steps[[1, 3]].tolist() == [0, 0]


class StayPut:
    """A per-env stateless policy: look from the reset view, keep each tool where it is (every episode times out)."""

    camera_set = "active"

    def reset(self):
        pass

    def observe(self, obs):
        return obs["extra"]["camera"]

    def act(self, obs):
        return torch.cat([obs["extra"]["tcp_pose"], obs["extra"]["gripper_open"][:, None]], -1)


@pytest.mark.gpu
def test_evaluation_over_parallel_envs_resets_ended_episodes_in_place():
    from ota_skill.evaluation.evaluator import evaluate
    from ota_skill.protocol import eval_seeds
    records = evaluate(StayPut(), "press_switch", 0, N + 2, num_envs=N)  # two envs take a second episode
    assert [r.env_seed for r in records] == eval_seeds(0, N + 2)
    assert all(r.end == "timeout" and r.length == 10 and len(r.entropy_initial) == 10 for r in records)
    assert all(not any(r.interacted) for r in records)


@pytest.mark.gpu
def test_training_collects_online_episodes_from_parallel_envs(tmp_path):
    import json
    from dataclasses import replace

    from ota_skill.agents.checkpoint import read_checkpoint
    from ota_skill.training.profiles import get_profile
    from ota_skill.training.trainer import train
    smoke = get_profile("smoke")
    profile = replace(smoke, overrides={**smoke.overrides, "updates": 12, "replay_ratio": 4}, num_envs=N)
    run_dir = train("press_switch", "ours", 0, profile, tmp_path / "run", progress=False, demo_root=tmp_path / "demos")
    _, meta = read_checkpoint(run_dir)
    assert meta["finished"] and meta["online_transitions"] >= N and meta["env_episode"] >= N
    rows = [json.loads(x) for x in (run_dir / "metrics.jsonl").read_text().splitlines()]
    ended = [r for r in rows if "train/episode_length" in r]
    assert [r["episode"] for r in ended] == list(range(1, len(ended) + 1))
