"""The prepared GPU check: its --cpu mode end to end on this machine, and the pieces it decides with."""

from __future__ import annotations

import json
import sys
import time

import pytest

from ota_skill.gpu_check import check as gpu_check
from ota_skill.gpu_check import measurements
from ota_skill.gpu_check.__main__ import main as gpu_check_main
from ota_skill.training.config import resolve

LAVAPIPE = ("GPU: llvmpipe (LLVM 15.0.6, 256 bits)\n  Supported: 1\n  Present:   0\n  cudaId:    -1\n  rayTrace:  1\n"
            "  cudaMode   -1\n")
"""`sapien.render.get_device_summary()` on this machine (software Vulkan)."""
NVIDIA = "GPU: NVIDIA H100 80GB HBM3\n  Supported: 1\n  Present:   1\n  cudaId:    0\n  rayTrace:  1\n  cudaMode   1\n"
"""The same summary's layout for a CUDA GPU with NVIDIA's Vulkan driver."""


@pytest.fixture(scope="module")
def cpu_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("gpu_check") / "report.json"
    code = gpu_check_main(["--cpu", "--out", str(out)])
    return code, out


def test_cpu_mode_runs_every_part_and_writes_one_report(cpu_report):
    code, out = cpu_report
    report = json.loads(out.read_text())
    assert code == 0 and report["mode"] == "cpu"
    assert list(out.parent.iterdir()) == [out]  # written atomically: no temp file left
    parts = report["parts"]
    assert {k: v["status"] for k, v in parts.items()} == dict.fromkeys(
        ["probe", "pytest_gpu", f"throughput/{measurements.TASK}/1", f"throughput/{measurements.YARDSTICK}/1",
         "training", "agents", "evaluation/1"], "ok")
    assert parts["probe"]["result"]["cpu_render"] and parts["probe"]["result"]["render_devices"]
    tests = parts["pytest_gpu"]["result"]
    assert tests["tests"] >= 1 and tests["failures"] == tests["errors"] == 0
    assert [s["part"] for s in report["skipped"]] == ["install"] and "--cpu" in report["skipped"][0]["reason"]


def test_cpu_mode_measures_throughput_against_pickcube_and_time_per_update(cpu_report):
    report = json.loads(cpu_report[1].read_text())
    (row,) = report["throughput"]
    assert row["num_envs"] == 1 and row["obs_mode"] == "rgb+depth"
    assert min(row["observe_env_steps_per_s"], row["act_env_steps_per_s"], row["yardstick_env_steps_per_s"]) > 0
    assert row["observe_s_over_yardstick_step_s"] > 0
    training = report["parts"]["training"]["result"]
    assert training["updates"] == gpu_check.CPU_UPDATES and training["base_profile"] == "smoke"
    assert 0 < training["seconds_per_update"] < training["total_s"]
    agents = report["parts"]["agents"]["result"]
    assert (agents["width"], agents["batch_size"]) == (8, 4) and agents["updates_per_s"] > 0
    evaluation = report["parts"]["evaluation/1"]["result"]
    assert (evaluation["num_envs"], evaluation["episodes"]) == (1, 1) and evaluation["seconds_per_episode"] > 0
    assert 1 <= evaluation["act_steps"] <= 10 and sum(evaluation["ends"].values()) == 1


def test_the_gpu_training_run_is_the_paper_scale_for_a_few_updates():
    cfg = resolve(measurements.METHOD, measurements.check_profile(True, gpu_check.GPU_UPDATES))
    paper = resolve(measurements.METHOD, "paper")
    assert (cfg.width, cfg.latent, cfg.batch_size, cfg.nbp_lr) == (paper.width, paper.latent, paper.batch_size,
                                                                    paper.nbp_lr)
    assert cfg.updates == gpu_check.GPU_UPDATES and cfg.demos == measurements.CHECK_DEMOS


def test_render_devices_from_sapiens_summary():
    software, nvidia = measurements.parse_device_summary(LAVAPIPE), measurements.parse_device_summary(NVIDIA + LAVAPIPE)
    assert software == [{"name": "llvmpipe (LLVM 15.0.6, 256 bits)", "Supported": 1, "Present": 0, "cudaId": -1,
                         "rayTrace": 1, "cudaMode": -1}]
    assert not measurements.renders_on_gpu(software) and measurements.renders_on_gpu(nvidia)
    assert not measurements.renders_on_gpu(measurements.parse_device_summary(""))


def test_a_child_that_hangs_or_crashes_is_recorded_not_raised():
    start = time.perf_counter()
    hung = gpu_check.run_child([sys.executable, "-c", "import time; print('started', flush=True); time.sleep(60)"], 2)
    assert hung.status == "timeout" and "started" in hung.tail and time.perf_counter() - start < 30
    crashed = gpu_check.run_child([sys.executable, "-c", "raise SystemExit(3)"], 30)
    assert crashed.status == "error" and "exit status 3" in crashed.tail
    fine = gpu_check.run_child([sys.executable, "-c", f"print({gpu_check.RESULT_MARK!r} + '{{\"a\": 1}}')"], 30)
    assert fine.status == "ok" and fine.result == {"a": 1}
    tests_failed = gpu_check.run_child([sys.executable, "-c", "raise SystemExit(1)"], 30, marked=False)
    assert tests_failed.status == "failed"
