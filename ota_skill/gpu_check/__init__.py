"""The GPU check, ``python -m ota_skill.gpu_check [--cpu]``: every GPU path checked in one run, written as one JSON
report.

On a CUDA machine (``scripts/gpu_check.sh`` first installs what ``scripts/prepare_gpu_carry.py`` carried
there), in this order (the measurements are in `measurements`, the runner in `check`): a probe (versions, CUDA, and
whether SAPIEN renders on the GPU: ``sapien.render.get_device_summary()``), ``pytest -m gpu``, env
throughput at num_envs `GPU_COUNTS` (observe and act steps per second of an OTA task against ManiSkill's
PickCube-v1 with a 128x128 RGB-D camera at the same counts), one `paper`-profile training run of `ours`
for `GPU_UPDATES` updates with its time per update, the NBP-layer update alone at that scale
(``benchmarks/bench_agents.py``), and the evaluation protocol of an untrained stack at num_envs 1, 16 and 64
(`EVALUATION_RUNS`: 100 episodes with partial resets at 16 and 64, time per episode beside one at a time). Without a
Vulkan device that renders on the GPU (no NVIDIA Vulkan driver) physics and network updates still run: throughput is
measured on state observations and the training run, which needs rendered demos and episodes, is skipped; the
report's ``skipped`` list says what was left out and why. ``--cpu`` runs the same steps on this machine at num_envs
1 with the `smoke` profile and no install step.

Each part runs in a child process with its own time limit (within ``--budget-s``), so a crash or a hang
costs that part only, and the report (``--out``) is rewritten atomically after every part: a run cut off
by the machine's time limit still leaves what it measured.
"""

