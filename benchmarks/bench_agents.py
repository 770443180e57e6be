"""Updates per second of one Q-attention layer (NBP: 16^3 Q-map + 218 head values) against its bare network cost.

Run: python3 benchmarks/bench_agents.py [--widths 64 8] [--latents 32 4] [--batches 128 8] [--iters 3] [--device cpu]
     [--threads 1]
For each (width, batch), with the inception bottleneck of the same position in --latents (paper: width 64,
latent 32; quick: 8, 4), on random replay contents (float16 voxels, as stored):
  fwd+bwd    one forward + backward of the online net on float32 tensors already on the device;
  net work   the network work of one update on such tensors: the online forward with grad, the online and
             target forwards on the next observation, backward, gradient clipping, Adam step, soft update;
  update     one full iteration: `PrioritizedReplayBuffer.sample` + `QAttentionLayer.update` (replay
             sampling, dtype/device conversion, TD target and loss, priorities, logs);
  sample+prep  `sample` and the float16 -> float32 / device conversion of the batch alone.
Yardsticks: update / net work, and (net work + sample+prep) / net work, which a shared, loaded CPU
disturbs less; budget < 1.30 (replay sampling and preprocessing add under 30%). And what the machine does with
the network: the fwd+bwd's floating-point work (`torch.utils.flop_counter`, convolutions and matmuls) per second
as a share of a 1024 x 1024 sgemm's in the same run (`of sgemm`). On 2 AMD EPYC cores (AVX2, one thread) the
quick net (width 8, latent 4, batch 8) reaches 0.13 of sgemm: oneDNN's 3D convolutions cost about the same per
voxel for 2 to 8 channels (a 4 -> 2 3x3x3 convolution at 16^3 x 8 takes 4.9 ms forward + backward, an 8 -> 8 one
7.1 ms), so the narrow net is bound by the per-voxel cost of its sixteen-odd convolutions at full resolution,
not by arithmetic; at width 16 it reaches 0.27, at width 32 0.46.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np
import torch

from ota_skill.agents.nbp import NBPAgent, NBPConfig
from ota_skill.agents.qattention import TASK_REWARD, QAttentionConfig, QAttentionLayer
from ota_skill.agents.replay import PrioritizedReplayBuffer

OVERHEAD_BUDGET = 1.30
"""Allowed ratio of a full update iteration to its bare network work."""


def filled_buffer(layer: QAttentionLayer, n: int, rng: np.random.Generator) -> PrioritizedReplayBuffer:
    """A buffer holding n random transitions of this layer."""
    specs = [TASK_REWARD, *layer.replay_elements()]
    buffer = PrioritizedReplayBuffer(specs, capacity=n, rng=rng)
    rows = {}
    for e in specs:
        if np.issubdtype(e.dtype, np.integer):
            rows[e.name] = rng.integers(0, 2, size=(n, *e.shape))
        else:
            rows[e.name] = rng.random((n, *e.shape), dtype=np.float32)
    buffer.add(rows, np.zeros(n, bool), np.zeros(n, bool))
    return buffer


def best_seconds(fns: dict[str, Callable[[], object]], iters: int, device: torch.device) -> dict[str, float]:
    """Fastest time (s) of each fn over `iters` rounds, called in turn (a shared CPU only ever slows a call): wall
    time on CUDA, on the CPU the calling thread's CPU time (the work runs in it at one torch thread), which other
    processes on the cores disturb far less than wall time."""
    clock = time.perf_counter if device.type == "cuda" or torch.get_num_threads() > 1 else time.thread_time
    times: dict[str, list[float]] = {k: [] for k in fns}
    for fn in fns.values():
        fn()  # warm-up
    for _ in range(iters):
        for k, fn in fns.items():
            if device.type == "cuda":
                torch.cuda.synchronize()
            start = clock()
            fn()
            if device.type == "cuda":
                torch.cuda.synchronize()
            times[k].append(clock() - start)
    return {k: min(v) for k, v in times.items()}


def sgemm_flops(device: torch.device, size: int = 1024, iters: int = 10) -> float:
    """FLOP/s of a size x size float32 matmul on the device (fastest of iters)."""
    a, b = torch.rand(size, size, device=device), torch.rand(size, size, device=device)
    return 2 * size**3 / best_seconds({"mm": lambda: a @ b}, iters, device)["mm"]


def fwd_bwd_flops(layer: QAttentionLayer, vox: torch.Tensor, prop: torch.Tensor) -> int:
    """Floating-point operations of one forward + backward of the online net (convolutions and matmuls)."""
    from torch.utils.flop_counter import FlopCounterMode
    with FlopCounterMode(display=False) as counter:
        q_map, head = layer.online(vox, prop)
        (q_map.mean() + head.mean()).backward()
    layer.online.zero_grad(set_to_none=True)
    return counter.get_total_flops()


def bench(width: int, latent: int, batch: int, iters: int, device: torch.device) -> dict[str, float]:
    """Times (s) of fwd+bwd, net work and update for one layer configuration."""
    agent = NBPAgent(NBPConfig(layer=QAttentionConfig(width=width, latent=latent)))
    agent.build(training=True, device=device)
    layer = agent.layer
    buffer = filled_buffer(layer, 2 * batch, np.random.default_rng(0))
    sample = buffer.sample(batch)
    k = layer.config.keys
    vox = sample[k.voxels].to(device, torch.float32)
    prop = sample[k.proprio].to(device)
    next_vox = sample[k.next_voxels].to(device, torch.float32)
    next_prop = sample[k.next_proprio].to(device)

    def fwd_bwd() -> None:
        q_map, head = layer.online(vox, prop)
        layer.optimizer.zero_grad(set_to_none=True)
        (q_map.mean() + head.mean()).backward()

    def net_work() -> None:
        q_map, head = layer.online(vox, prop)
        with torch.no_grad():
            layer.online(next_vox, next_prop)
            layer.target(next_vox, next_prop)
        layer.optimizer.zero_grad(set_to_none=True)
        (q_map.mean() + head.mean()).backward()
        torch.nn.utils.clip_grad_value_(layer.online.parameters(), layer.config.grad_clip)
        layer.optimizer.step()
        layer.soft_update()

    def update() -> None:
        batch_ = buffer.sample(batch)
        agent.update(0, batch_)
        buffer.update_priorities(batch_["indices"], agent.priorities)

    def sample_prep() -> None:
        for v in buffer.sample(batch).values():
            v.to(device, torch.float32 if v.is_floating_point() else v.dtype)

    times = best_seconds({"fwd_bwd": fwd_bwd, "net": net_work, "update": update, "prep": sample_prep}, iters, device)
    return {**times, "flops": fwd_bwd_flops(layer, vox, prop)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--widths", type=int, nargs="+", default=[64, 8], help="U-Net widths (kernels)")
    parser.add_argument("--latents", type=int, nargs="+", default=[32, 4],
                        help="inception bottleneck of each width, in the same order")
    parser.add_argument("--batches", type=int, nargs="+", default=[128, 8], help="batch sizes")
    parser.add_argument("--iters", type=int, default=3, help="timed rounds after a warm-up; fastest kept")
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu", help="torch device")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1, as a grid's Ray worker)")
    args = parser.parse_args()
    if len(args.latents) != len(args.widths):
        parser.error(f"--latents needs one value per width ({len(args.widths)}), got {len(args.latents)}")
    device = torch.device(args.device)
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    name = torch.cuda.get_device_name(device) if device.type == "cuda" else f"cpu x{torch.get_num_threads()} threads"
    print(f"device: {name}, torch {torch.__version__}, fastest of {args.iters} interleaved rounds")
    sgemm = sgemm_flops(device)
    print(f"sgemm 1024^3: {sgemm / 1e9:.1f} GFLOP/s")
    print(f"{'width':>5} {'latent':>6} {'batch':>5} {'fwd+bwd s':>10} {'GFLOP':>6} {'of sgemm':>8} {'net work s':>10} "
          f"{'update s':>9} {'updates/s':>9} {'sample+prep s':>13} {'upd/fwdbwd':>10} {'upd/net':>8} "
          f"{'(net+prep)/net':>14}  budget")
    worst = 0.0
    for width, latent in zip(args.widths, args.latents):
        for batch in args.batches:
            t = bench(width, latent, batch, args.iters, device)
            ratio, prep_ratio = t["update"] / t["net"], (t["net"] + t["prep"]) / t["net"]
            worst = max(worst, ratio)
            share = t["flops"] / t["fwd_bwd"] / sgemm
            print(f"{width:>5} {latent:>6} {batch:>5} {t['fwd_bwd']:>10.4f} {t['flops'] / 1e9:>6.2f} {share:>8.2f} "
                  f"{t['net']:>10.4f} {t['update']:>9.4f} "
                  f"{1 / t['update']:>9.2f} {t['prep']:>13.4f} {t['update'] / t['fwd_bwd']:>10.2f} {ratio:>8.2f} "
                  f"{prep_ratio:>14.3f}  {'ok' if max(ratio, prep_ratio) < OVERHEAD_BUDGET else 'OVER'}", flush=True)
    print(f"worst update / net work: {worst:.2f} (budget {OVERHEAD_BUDGET})")


if __name__ == "__main__":
    main()
