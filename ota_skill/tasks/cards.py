"""``python -m ota_skill.tasks.cards``: the task cards and the gallery under ``tasks/``.

Each card (``tasks/<name>.md``) is generated from the task module itself: its docstring (what
the task is, its RLBench source, occlusion, randomisation, success, how the port differs),
the class constants with their documented units, where the robot stands and how far the demo
keyframes lie from its shoulder (`ota_skill.tasks.reach.survey`), the VOR numbers of
``tasks/vor/vor.csv`` (``python -m ota_skill.vor --all``) when present, and one initial scene (seed 0)
rendered from front / overhead / wrist / the first demo viewpoint. ``tasks/README.md`` is the gallery.
"""

from __future__ import annotations

import argparse
import ast
import inspect
import io
import sys
from pathlib import Path

import pandas as pd

from ota_skill import tasks
from ota_skill.tasks import reach
from ota_skill.utils.files import atomic_write

VIEWS = ("front", "overhead", "wrist", "active")
"""Cameras shown on a card; 'active' is placed at the first demo viewpoint."""


def documented_constants(cls: type) -> list[tuple[str, str, str]]:
    """(name, value, docstring) of the class constants that carry a docstring, in source order."""
    tree = ast.parse(inspect.getsource(cls))
    body = tree.body[0].body
    out = []
    for stmt, nxt in zip(body, body[1:]):
        if isinstance(stmt, ast.Assign) and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant):
            for target in stmt.targets:
                names = [t.id for t in (target.elts if isinstance(target, ast.Tuple) else [target])]
                for name in names:
                    out.append((name, repr(getattr(cls, name)), str(nxt.value.value).strip()))
    return out


def render_views(task: str, out_dir: Path) -> dict[str, str]:
    """Save one initial scene (seed 0) from each card camera as PNG; returns camera -> file name."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    env = tasks.make(task, camera_set="front+overhead+wrist+active", render_backend="cpu")
    env.reset(seed=0)
    base = env.unwrapped
    base.set_viewpoint(base.demo_keyframes()[0].view)
    obs = base.get_obs()
    files = {}
    for cam in VIEWS:
        name = f"{task}_{cam}.png"
        buf = io.BytesIO()
        plt.imsave(buf, obs["sensor_data"][cam]["rgb"][0].cpu().numpy(), format="png")
        atomic_write(out_dir / "images" / name, lambda f, b=buf: f.write(b.getvalue()))
        files[cam] = name
    env.close()
    return files


def survey(task: str) -> reach.Survey:
    """`reach.survey` of a task over `reach.SEEDS`, on an env of its own that renders nothing."""
    env = tasks.make(task, render_backend="none", obs_mode="state_dict")
    try:
        return reach.survey(env)
    finally:
        env.close()


def reach_lines(task: str, s: reach.Survey) -> list[str]:
    """The card's section on where the robot stands and how far its demo keyframes lie from the shoulder."""
    cls = tasks.env_class(task)
    seeds = f"seeds {reach.SEEDS.start}-{reach.SEEDS.stop - 1}"
    (low, high), (near, far) = reach.REACH, s.bounds_ahead
    gap = ("beyond PhysX's contact distance from every object" if s.clearance == float("inf")
           else f"{100 * s.clearance:.1f} cm from the nearest object")
    lines = ["## Reach", "", f"The robot base stands at x = {cls.ROBOT_BASE[0] + cls.ROBOT_ADVANCE:.3f} m, "
             f"`ROBOT_ADVANCE` = {cls.ROBOT_ADVANCE} m ahead of ManiSkill's {cls.ROBOT_BASE[0]} m; the rest pose "
             f"turns joint 1 by `REST_TURN` = {cls.REST_TURN} rad. Demo keyframes over {seeds}, distance from the "
             f"shoulder (`{reach.SHOULDER_LINK}`):", "",
             "| keyframe | min (m) | max (m) |", "|---|---|---|"]
    lines += [f"| {name} | {lo:.3f} | {hi:.3f} |"
              for name, lo, hi in zip(s.names, s.distances.min(0).values.tolist(), s.distances.max(0).values.tolist())]
    lines += [f"| all | {float(s.distances.min()):.3f} | {float(s.distances.max()):.3f} |", "",
              f"Every keyframe lies within {low}-{high} m of the shoulder (`tests/test_layout.py`). At reset the "
              f"resting robot stands {gap} over the same seeds. The NBV workspace (`SCENE_BOUNDS`) runs "
              f"{near:.3f} to {far:.3f} m ahead of the shoulder (RLBench's about 0.02 to 1.02 m, ARM's -0.03 to "
              f"0.97 m).", ""]
    return lines


def card(task: str, images: dict[str, str], vor: pd.DataFrame | None, where: reach.Survey | None = None) -> str:
    """Markdown card of one task (`where`: its `survey`, measured here when not given)."""
    cls = tasks.env_class(task)
    doc = inspect.getdoc(inspect.getmodule(cls)) or ""
    title, _, rest = doc.partition("\n")
    lines = [f"# {title}", "", rest.strip(), "", "## Constants", "", "| name | value | meaning |", "|---|---|---|"]
    lines += [f"| `{n}` | `{v}` | {' '.join(d.replace('|', '/').split())} |" for n, v, d in documented_constants(cls)]
    lines += [""] + reach_lines(task, where if where is not None else survey(task))[:-1]
    lines += ["", "## Viewpoint occlusion rate (normalised by the demo viewpoint)", ""]
    rows = None if vor is None else vor[vor.task == task]
    if rows is None or rows.empty:
        lines.append("Not measured yet: run `python -m ota_skill.vor --all`.")
    else:
        n = int(rows.demos.iloc[0])
        lines += [f"Over {n} demonstrations (`python -m ota_skill.vor --task {task} --demos {n}`).", "",
                  "| camera | VOR | normalised |", "|---|---|---|"]
        lines += [f"| {r.camera} | {r.vor:.3f} | {r.normalised:.3f} |" for r in rows.itertuples()]
    lines += ["", "## Initial scene (seed 0)", "", "| " + " | ".join(("front", "overhead", "wrist", "demo viewpoint")) + " |",
              "|---|---|---|---|", "| " + " | ".join(f"![{c}](images/{images[c]})" for c in VIEWS) + " |", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m ota_skill.tasks.cards", description=__doc__.splitlines()[0])
    p.add_argument("--out", default="tasks", help="folder of the cards (default %(default)s)")
    p.add_argument("--tasks", default=",".join(tasks.TASK_IDS), help="comma-separated task names")
    args = p.parse_args(argv)
    out = Path(args.out)
    names = [t for t in args.tasks.split(",") if t]
    try:
        [tasks.env_id(n) for n in names]
    except ValueError as e:
        p.error(str(e))
    vor_csv = out / "vor" / "vor.csv"
    vor = pd.read_csv(vor_csv) if vor_csv.exists() else None
    gallery = ["# Task gallery", "", "Generated by `python -m ota_skill.tasks.cards`; one initial scene (seed 0) per task.", "",
               "| task | front | overhead | wrist | demo viewpoint |", "|---|---|---|---|---|"]
    for name in names:
        images = render_views(name, out)
        text = card(name, images, vor)
        atomic_write(out / f"{name}.md", lambda f, t=text: f.write(t.encode()))
        gallery.append(f"| [{name}]({name}.md) | " + " | ".join(f"![{c}](images/{images[c]})" for c in VIEWS) + " |")
        print(f"wrote {out / name}.md")
    if vor is not None:
        gallery += ["", "Normalised VOR per camera: `tasks/vor/vor.csv`; bar chart:", "", "![VOR](vor/vor.png)"]
    atomic_write(out / "README.md", lambda f: f.write("\n".join(gallery + [""]).encode()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
