"""Behaviour cloning on a ManiSkill export of ota-skill demos, written out as a submission folder.

    python docs/examples/flat_bc/train.py TRAJECTORY.h5 SUBMISSION_DIR [--steps 500] [--name flat_bc]

It reads the export with ManiSkill's own ``ManiSkillTrajectoryDataset`` (every env step's observation and action
row), fits `policy.Net` to the rows by mean squared error, and writes ``SUBMISSION_DIR`` with ``policy.py`` (a copy of
the one beside this file), ``weights.safetensors`` and ``submission.json``; check it with
``python3 -m ota_skill.submissions validate SUBMISSION_DIR``. See docs/train-your-own-policy.md.
"""

import argparse
import json
import shutil
import sys
from pathlib import Path

import torch
from mani_skill.trajectory.dataset import ManiSkillTrajectoryDataset
from safetensors.torch import save_file

from ota_skill.demos.export.features import image, state_vector
from ota_skill.names import ENV_IDS

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from policy import Net  # noqa: E402  (the network the submission rebuilds)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("trajectory", type=Path, help="the .h5 of python -m ota_skill.demos export --format maniskill")
    p.add_argument("out", type=Path, help="the submission folder to write (must not exist)")
    p.add_argument("--steps", type=int, default=500, help="Adam steps (default %(default)s)")
    p.add_argument("--batch", type=int, default=64, help="batch size (default %(default)s)")
    p.add_argument("--name", default="flat_bc", help="the submission's name (default %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="torch seed (default %(default)s)")
    args = p.parse_args(argv)
    if args.out.exists():
        p.error(f"{args.out} exists")

    data = ManiSkillTrajectoryDataset(str(args.trajectory))  # all steps but each episode's last observation
    task = {env_id: name for name, env_id in ENV_IDS.items()}[data.env_id.rpartition(":")[2]]
    states = torch.as_tensor(state_vector(data.obs))
    pictures = torch.as_tensor(image(data.obs))
    actions = torch.as_tensor(data.actions, dtype=torch.float32)

    torch.manual_seed(args.seed)
    net = Net()
    net.state_mean.copy_(states.mean(0))
    net.state_std.copy_(states.std(0).clamp(min=1e-3))
    net.action_mean.copy_(actions.mean(0))
    net.action_std.copy_(actions.std(0).clamp(min=1e-3))
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    for step in range(1, args.steps + 1):
        idx = torch.randint(len(actions), (min(args.batch, len(actions)),))
        loss = torch.nn.functional.mse_loss(net(states[idx], pictures[idx]), actions[idx])
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step % max(1, args.steps // 5) == 0 or step == args.steps:
            print(f"step {step}: loss {loss.item():.5f}", flush=True)

    args.out.mkdir(parents=True)
    save_file({k: v.contiguous() for k, v in net.state_dict().items()}, str(args.out / "weights.safetensors"))
    shutil.copy(HERE / "policy.py", args.out / "policy.py")
    manifest = {"name": args.name, "authors": ["you"], "entry_point": "policy:Policy",
                "weights": "weights.safetensors", "tasks": [task], "camera_set": "active", "privileged": False,
                "description": f"behaviour cloning on {len(data.episodes)} exported demos of {task}, {args.steps} "
                               f"Adam steps (docs/examples/flat_bc/train.py)"}
    (args.out / "submission.json").write_text(json.dumps(manifest, indent=2) + "\n")
    print(f"wrote {args.out}; check it with: python3 -m ota_skill.submissions validate {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
