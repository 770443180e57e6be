#!/usr/bin/env bash
# The LeRobot export as LeRobot reads it: LeRobot 0.4.4 (the newest for Python 3.11) in a venv of its own, never in
# the project's environment (it pins torch < 2.11, huggingface-hub < 0.36, wandb < 0.25 and opencv-python-headless
# against the project's torch 2.13, hub 2.7, wandb 0.31 and opencv-python). Its LeRobotDataset loads the export
# (meta, frames, PNG pictures, stats), delta_timestamps windows work, a DataLoader batches it, and, with
# LEROBOT_TRAIN_STEPS > 0, lerobot-train fits its diffusion policy for that many steps on the CPU (a short horizon:
# press_switch demos are 6 env steps, and diffusion's default drop_n_last_frames=7 leaves no frame to sample, on
# which lerobot-train loops forever without a word).
#   the dataset: DATASET_DIR, or (default) 2 demos of press_switch recorded and exported here
#   the venv: $LEROBOT_VENV when set (made once, reused), else a temporary one (pip pulls about 8 GB: torch 2.10
#   with its CUDA libraries, as PyPI has it; 5.5 min here)
# Usage: bash scripts/check_lerobot.sh [DATASET_DIR]     (after scripts/setup.sh; needs PyPI)
set -euo pipefail
DATASET=${1:+$(cd "$1" && pwd)}   # absolute, before leaving the caller's folder
cd "$(dirname "$0")/.."

PY=${PYTHON:-python3}
LEROBOT=${LEROBOT_SPEC:-lerobot==0.4.4}
WORK=$(mktemp -d "${TMPDIR:-/tmp}/ota_lerobot.XXXXXX")
trap 'rm -rf "$WORK"' EXIT

if [ -z "$DATASET" ]; then
  OTA_DEMO_DIR="$WORK/demos" $PY -m ota_skill.demos --task press_switch --episodes 2
  OTA_DEMO_DIR="$WORK/demos" $PY -m ota_skill.demos export --task press_switch --format lerobot --out "$WORK/dataset"
  DATASET="$WORK/dataset"
fi

VENV=${LEROBOT_VENV:-$WORK/venv}
if [ ! -x "$VENV/bin/python" ]; then
  $PY -m venv "$VENV"
fi
"$VENV/bin/python" -c "import lerobot" 2>/dev/null || "$VENV/bin/python" -m pip install -q "$LEROBOT"

cd "$WORK"   # nothing of the checkout on sys.path: LeRobot reads the files only
HF_HUB_OFFLINE=1 "$VENV/bin/python" - "$DATASET" <<'EOF'
import json
import sys
from pathlib import Path

import torch
from lerobot.datasets.lerobot_dataset import CODEBASE_VERSION, LeRobotDataset

root = Path(sys.argv[1])
info = json.loads((root / "meta/info.json").read_text())
ds = LeRobotDataset("local/ota_skill", root=root)
assert (ds.num_episodes, ds.num_frames) == (info["total_episodes"], info["total_frames"]), (ds.num_episodes, ds.num_frames)
assert ds.meta.camera_keys == ["observation.images.active"], ds.meta.camera_keys
item = ds[0]
width = len(info["features"]["observation.state"]["names"])
assert item["observation.state"].shape == (width,) and item["action"].shape == (10,), item
h, w, _ = info["features"]["observation.images.active"]["shape"]
picture = item["observation.images.active"]
assert picture.shape == (3, h, w) and picture.dtype == torch.float32 and 0 <= picture.min() <= picture.max() <= 1
assert torch.isfinite(torch.stack([ds[i]["action"] for i in range(len(ds))])).all()
phase = info["features"]["observation.state"]["names"].index("phase")
assert [float(ds[i]["observation.state"][phase]) for i in range(2)] == [0.0, 1.0]
assert ds.meta.stats["observation.state"]["mean"].shape == (width,)
assert isinstance(item["task"], str) and item["task"]
windows = LeRobotDataset("local/ota_skill", root=root, delta_timestamps={
    "action": [i / ds.fps for i in range(4)], "observation.images.active": [-1 / ds.fps, 0.0]})
window = windows[1]
assert window["action"].shape == (4, 10) and window["observation.images.active"].shape == (2, 3, h, w)
batch = next(iter(torch.utils.data.DataLoader(ds, batch_size=4, shuffle=True)))
assert batch["observation.state"].shape == (4, width) and batch["observation.images.active"].shape == (4, 3, h, w)
print(f"check_lerobot: LeRobotDataset (format {CODEBASE_VERSION}) loads {root}: {ds.num_episodes} episodes, "
      f"{ds.num_frames} frames, state {width}, action 10, picture 3x{h}x{w}")
EOF

STEPS=${LEROBOT_TRAIN_STEPS:-0}
if [ "$STEPS" -gt 0 ]; then
  HF_HUB_OFFLINE=1 "$VENV/bin/lerobot-train" --dataset.repo_id=local/ota_skill --dataset.root="$DATASET" \
    --policy.type=diffusion --policy.device=cpu --policy.push_to_hub=false --wandb.enable=false \
    --policy.horizon=4 --policy.n_action_steps=2 --policy.n_obs_steps=1 --policy.drop_n_last_frames=2 \
    '--policy.down_dims=[64,128]' \
    --steps="$STEPS" --batch_size=2 --num_workers=0 --eval_freq=0 --save_freq="$STEPS" --log_freq=1 \
    --output_dir="$WORK/train"
  test -d "$WORK/train/checkpoints"
  echo "check_lerobot: lerobot-train (diffusion) ran $STEPS steps on it"
fi
