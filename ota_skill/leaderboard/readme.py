"""The generated tables of the README and the docs, built from committed files
(``python -m ota_skill.leaderboard --readme``).

Each table sits between ``<!-- table: <name> (...) -->`` and ``<!-- end table -->`` in one of
`cli.GENERATED_DOCS` (the README's leaderboard snapshot, the VOR table in ``docs/tasks.md``, the profiles in
``docs/methods.md``, the measurement log in ``docs/results.md``); `README_TABLES` names its source file and its
builder. ``--readme`` rewrites the tables in place, ``--readme --check`` fails where a committed table differs from
what its file gives. Numbers are rounded half up from their decimal form (0.075 -> 0.08), as a reader would; the
snapshot prints its averages as LEADERBOARD.md does.
"""
import json
import re
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from ota_skill.leaderboard.compute import compute_points, compute_table
from ota_skill.leaderboard.display import markdown_table, method_label
from ota_skill.leaderboard.fit_tables import CURVE_NAME, fit_seeds_table, fit_table, waypoint_offset_table
from ota_skill.leaderboard.fit_tables import half_up as _round
from ota_skill.leaderboard.paper import read_paper_results
from ota_skill.leaderboard.store import read_records, read_results
from ota_skill.names import METHODS, TASKS, paper_name
from ota_skill.training.profiles import PROFILES, describe
from ota_skill.utils.files import atomic_write_text

CAMERAS = ("front", "overhead", "wrist")
"""The fixed cameras of the VOR table, in its column order."""
WORST_MARGIN = 0.05
"""A camera is among the paper's worst for a task when its C2F SR (Table I) is within this of the lowest."""
LOW_OCCLUSION_SR = 0.8
"""When even the worst camera's C2F SR reaches this, no camera is the worst (low occlusion)."""
SNAPSHOT_ROWS = 5
"""Rows of the README's leaderboard snapshot."""


def outcomes_table(csv: Path) -> str:
    """How the episodes end, mean over the tasks, the project's methods by success (`result_proportion_quick.csv`)."""
    df = pd.read_csv(csv)
    df = df[df.method.isin([paper_name[m] for m in METHODS])].sort_values("success", kind="stable")
    cols = ["success", "timeout", "execution failure"]
    return markdown_table(pd.DataFrame({"method": df.method, **{c: [_round(x, 2) for x in df[c]] for c in cols}}))


def levers_table(csv: Path) -> str:
    """Ours at quick with one TD change at a time (`benchmarks/quick_levers.py` -> `quick_levers.csv`)."""
    df = pd.read_csv(csv)

    def strict(row) -> str:
        return "" if pd.isna(row.strict_sr) else f"{_round(row.strict_sr, 1)} / {_round(row.strict_ef, 1)}"

    return markdown_table(pd.DataFrame({
        "task": df.task, "variant": df.variant,
        "NBP within one voxel: all / final / others": [
            " / ".join(_round(r[c], 2) for c in ("nbp_within_1", "nbp_final_within_1", "nbp_other_within_1"))
            for _, r in df.iterrows()],
        "NBV ROI within one voxel": [_round(x, 2) for x in df.nbv_within_1],
        **{k.upper(): [_round(x, 1) for x in df[k]] for k in ("sr", "ef", "to")},
        "strict executor: SR / EF": [strict(r) for r in df.itertuples()]}))


def worst_cameras(paper: pd.DataFrame) -> dict[str, tuple[str, ...]]:
    """Per task, the fixed camera(s) with which the paper's C2F did worst (Table I SR; `WORST_MARGIN`), or none
    where every camera reached `LOW_OCCLUSION_SR`."""
    sr = paper[(paper.table == "Table I") & (paper.metric == "sr") & (paper.statistic == "mean")
               & paper.method.isin([f"c2f_{c}" for c in CAMERAS]) & (paper.task != "avg")]
    out = {}
    for task, rows in sr.groupby("task"):
        by_camera = {m.removeprefix("c2f_"): v for m, v in zip(rows.method, rows.value)}
        low = min(by_camera.values())
        out[task] = () if low >= LOW_OCCLUSION_SR else tuple(c for c in CAMERAS if by_camera[c] <= low + WORST_MARGIN)
    return out


def vor_table(csv: Path) -> str:
    """Normalised VOR per fixed camera (`ota_skill.vor` -> `tasks/vor/vor.csv`), the paper's worst camera in bold."""
    vor = pd.read_csv(csv).pivot(index="task", columns="camera", values="normalised")
    worst = worst_cameras(read_paper_results())
    rows = []
    for task in vor.index:
        cells = {c: _round(vor.loc[task, c], 2) for c in CAMERAS}
        rows.append({"task": task, **{c: f"**{v}**" if c in worst[task] else v for c, v in cells.items()},
                     "paper's worst camera": " and ".join(worst[task]) or "none (low occlusion)"})
    return markdown_table(pd.DataFrame(rows))


NBP_AT_LAST = "NBP within one voxel at the last: final / others"
"""The updates table's column of the last check's NBP position accuracy."""


def updates_table(folder: Path) -> str:
    """Success against updates at quick's settings, one row per task, method and seed, from the plain learning curves in
    `folder` (`benchmarks/learning_curve.py --updates N --every K --episodes 10`), with the last check's
    execution-failure share and NBP accuracy; last, per method, the mean over its tasks (each task's seeds averaged
    first)."""
    rows = []
    for path in sorted(folder.glob("*.curve.json")):
        if not (m := CURVE_NAME.match(path.name)) or m["sets"]:
            continue
        curve = json.loads(path.read_text())
        last = curve[-1]
        nbp = " / ".join(_round(last[f"nbp/{part}/voxel_within_1"], 2) for part in ("final", "other"))
        rows.append({"task": m["task"], "method": paper_name.get(m["method"], m["method"]), "seed": int(m["seed"] or 0),
                     **{f"SR at {c['updates']}": c["eval/sr"] for c in curve},
                     "EF at the last": last["eval/ef"], NBP_AT_LAST: nbp})
    df = pd.DataFrame(rows).sort_values(["task", "method", "seed"], kind="stable", ignore_index=True)
    checks = sorted((c for c in df.columns if c.startswith("SR at")), key=lambda c: int(c.split()[-1]))
    df = df[["task", "method", "seed", *checks, "EF at the last", NBP_AT_LAST]]
    numeric = [*checks, "EF at the last"]
    per_task = df.groupby(["method", "task"], sort=False)[numeric].mean()
    means = [{"task": f"mean over {len(tasks)} task{'s' * (len(tasks) != 1)}", "method": method, "seed": "",
              **tasks.mean().to_dict(), NBP_AT_LAST: ""}
             for method, tasks in per_task.groupby(level="method", sort=False)]
    df = pd.concat([df, pd.DataFrame(means)], ignore_index=True)
    for c in numeric:
        df[c] = [_round(x, 2) if pd.notna(x) else "" for x in df[c]]  # "": a curve without that check
    return markdown_table(df)


SCALES = {"-width8-latent4": "width 8 / latent 4 / batch 8", "-width16-latent8": "width 16 / latent 8 / batch 8",
          "-width8-latent4-batch_size16": "width 8 / latent 4 / batch 16"}
"""A scale-sweep curve's ``--set`` changes (`benchmarks/scale_sweep.sh`) -> the net and batch it trains."""


def scale_table(folder: Path) -> str:
    """SR and NBP accuracy against training CPU-minutes per scale, from the scale sweep's curves in `folder`
    (`benchmarks/scale_sweep.sh`): per scale and check, its updates, the mean training CPU-minutes of its runs, the
    SR of each task (mean over the seeds), their mean, and the NBP position within one voxel of the held-out
    keyframes (mean over every run)."""
    rows = []
    for path in sorted(folder.glob("*.curve.json")):
        if not (m := CURVE_NAME.match(path.name)) or m["sets"] not in SCALES:
            raise ValueError(f"{path}: not a scale-sweep curve (<task>__ours__quick-<updates>[-<scale>][-seed<k>])")
        for check, c in enumerate(json.loads(path.read_text()), 1):
            rows.append({"scale": SCALES[m["sets"]], "check": check, "updates": c["updates"], "task": m["task"],
                         "seed": int(m["seed"] or 0), "cpu_min": c["train_cpu_s"] / 60, "sr": c["eval/sr"],
                         "nbp": c["nbp/voxel_within_1"]})
    df = pd.DataFrame(rows)
    df = df.sort_values("scale", key=lambda s: s.map(list(SCALES.values()).index), kind="stable")
    g = df.groupby(["scale", "check"], sort=False)
    out = g.agg(updates=("updates", "first"), cpu=("cpu_min", "mean"), nbp=("nbp", "mean"), runs=("seed", "size"))
    sr = df.pivot_table(index=["scale", "check"], columns="task", values="sr", aggfunc="mean", sort=False)
    out = out.join(sr.add_prefix("SR ")).assign(**{"SR mean": sr.mean(axis=1)}).reset_index()
    out = out.rename(columns={"cpu": "training CPU-min", "nbp": "NBP within one voxel"})
    cols = ["scale", "updates", "training CPU-min", *[c for c in out.columns if c.startswith("SR ")],
            "NBP within one voxel", "runs"]
    out = out[cols]
    for c in cols[2:-1]:
        out[c] = [_round(x, 2) for x in out[c]]
    return markdown_table(out)


def phases_table(csv: Path) -> str:
    """Where a benchmark run's CPU goes, per method and task (`benchmarks/bench_phases.py`): setup, the update loop
    and the evaluation, CPU seconds; the share that is not the update loop; and whether the run rendered the demos'
    fixed-camera views (the first run of a task and camera does) or read them from the cache."""
    df = pd.read_csv(csv)
    out = pd.DataFrame({"code": df.git_commit, "method": [paper_name.get(m, m) for m in df.method], "task": df.task,
                        "updates": df.updates,
                        "setup CPU-s": df.setup_cpu_s, "updates CPU-s": df.updates_cpu_s,
                        "evaluation CPU-s": df.evaluation_cpu_s, "not updates": df.other_share,
                        "demo views": ["not recorded" if pd.isna(mb) else "rendered" if mb > 0 else "cached"
                                       for mb in df.views_rendered_mb]})
    for c in ("setup CPU-s", "updates CPU-s", "evaluation CPU-s"):
        out[c] = [_round(x, 1) for x in out[c]]
    out["not updates"] = [_round(x, 2) for x in out["not updates"]]
    return markdown_table(out)


def seeds_table(folder: Path) -> str:
    """SR at the last check per training seed of each (task, method, variant) in `folder`
    (`benchmarks/learning_curve.py --seed K [--set ...]`), with the means over seeds of SR, EF and NBP position
    within one voxel; a variant is quick's settings plus its ``--set`` changes."""
    rows = []
    for path in sorted(folder.glob("*.curve.json")):
        if not (m := CURVE_NAME.match(path.name)):
            raise ValueError(f"{path}: not a learning curve's name (<task>__<method>__quick-<updates>...)")
        last = json.loads(path.read_text())[-1]
        rows.append({"task": m["task"], "method": paper_name.get(m["method"], m["method"]),
                     "variant": m["sets"].lstrip("-") or "quick", "updates": int(m["updates"]),
                     "seed": int(m["seed"] or 0), "sr": last["eval/sr"], "ef": last["eval/ef"],
                     "nbp": last["nbp/voxel_within_1"]})
    df = pd.DataFrame(rows)
    seeds = sorted(df.seed.unique())
    out = []
    for (task, method, variant, updates), g in df.groupby(["task", "method", "variant", "updates"], sort=True):
        by_seed = dict(zip(g.seed, g.sr))
        out.append({"task": task, "method": method, "variant": variant, "updates": updates,
                    **{f"SR seed {s}": _round(by_seed[s], 1) if s in by_seed else "" for s in seeds},
                    "mean SR": _round(g.sr.mean(), 2), "mean EF": _round(g.ef.mean(), 2),
                    "mean NBP within one voxel": _round(g.nbp.mean(), 2)})
    return markdown_table(pd.DataFrame(out))


def seed_grid_table(csv: Path) -> str:
    """Per method, SR per task as the mean over its training seeds with their range, then the mean over the
    tasks and the seeds' count; lowest mean first, as the outcomes table (`bench --seeds K --results <csv>`)."""
    df = pd.read_csv(csv)
    df = df[df.method.isin(METHODS)]
    tasks = sorted(df.task.unique())
    rows = []
    for method, g in df.groupby("method"):
        if missing := sorted(set(tasks) - set(g.task)):
            raise ValueError(f"{csv}: {method} has no rows for {missing}, so its mean over the tasks would mislead")
        by_task = g.groupby("task").agg(sr=("sr", "mean"), low=("sr", "min"), high=("sr", "max"), ef=("ef", "mean"))
        cells = {t: f"{_round(r.sr, 2)} ({_round(r.low, 1)}-{_round(r.high, 1)})" for t, r in by_task.iterrows()}
        rows.append({"method": paper_name[method], **cells, "mean": by_task.sr.mean(), "mean EF": by_task.ef.mean(),
                     "seeds": g.seed.nunique()})
    out = pd.DataFrame(rows).sort_values("mean", kind="stable", ignore_index=True)
    for c in ("mean", "mean EF"):
        out[c] = [_round(x, 2) for x in out[c]]
    return markdown_table(out)


def standard_compute_table(csv: Path) -> str:
    """The rows of LEADERBOARD.md's compute section at profile `standard`: each method's mean SR at each update count
    with its interval, beside the paper's (from the results file and its episode records, as `generate.render`)."""
    df = read_results(csv)
    df = df[df.profile == "standard"]
    if df.empty:
        raise ValueError(f"{csv}: no rows at profile standard")
    return compute_table(compute_points(df, read_records(df, csv)))


def snapshot_table(csv: Path) -> str:
    """The leaderboard's top `SNAPSHOT_ROWS` rows for the README: of the profile with the most rows that cover every
    task at its protocol (`Profile.episodes` per seed, `Profile.seeds` seeds; the largest profile of those tied), so
    the table where the most methods meet, those rows (methods and submissions) by their mean SR over the tasks
    (each task's seeds averaged first; printed as LEADERBOARD.md prints its averages), with the updates and the
    profile they are at; no rank, which only the intervals of LEADERBOARD.md can give. Where no profile has such a
    row, the same of the rows that cover every task with fewer seeds or episodes, their cell saying the protocol
    they fall short of."""
    df = pd.read_csv(csv)
    for complete in (True, False):
        found = [out for p in reversed(list(PROFILES)) if (out := _snapshot_rows(df[df.profile == p], p, complete))]
        if found:
            out = max(found, key=len)  # the first of the longest: the largest profile on ties
            top = pd.DataFrame(out).sort_values("sr", ascending=False, kind="stable").head(SNAPSHOT_ROWS)
            shown = [f"{x:.2f}" for x in top.sr]  # as LEADERBOARD.md prints an average
            return markdown_table(top.assign(sr=shown).rename(
                columns={"sr": f"SR, mean over the {len(TASKS)} tasks"}))
    raise ValueError(f"{csv}: no row covers every task")


def _snapshot_rows(rows: pd.DataFrame, profile: str, complete: bool) -> list[dict]:
    """`snapshot_table`'s rows of one profile: per method or submission that has every task (at the profile's
    protocol where `complete`), its mean SR over the tasks at its most updates."""
    protocol, out = PROFILES[profile], []
    for (method, sub), g in rows.groupby(["method", "submission"], sort=True):
        g = g[g.updates.fillna(-1) == g.updates.fillna(-1).max()]
        per_task = g.groupby("task").agg(sr=("sr", "mean"), seeds=("seed", "nunique"), episodes=("episodes", "min"))
        short = (per_task.seeds < protocol.seeds).any() or (per_task.episodes < protocol.episodes).any()
        if set(per_task.index) != set(TASKS) or (complete and short):
            continue
        privileged = g.notes.fillna("").str.contains("privileged").any()
        shape = f"{per_task.episodes.min()}×{per_task.seeds.min()}"
        updates = g.updates.dropna()[lambda u: u > 0]  # a submission records none (or 0)
        out.append({"method": method_label(method, sub) + " (privileged)" * privileged, "sr": per_task.sr.mean(),
                    "episodes × seeds per task": shape + f" (protocol {protocol.episodes}×{protocol.seeds})" * short,
                    "updates": f"{int(updates.max())}" if len(updates) else "–",
                    "profile": f"`{profile}`"})
    return out


def profiles_table(source: Path) -> str:
    """The training profiles (`ota_skill.training.profiles`, whose module `source` is): per profile its evaluation
    protocol and what it changes against the released settings (`profiles.describe`)."""
    return markdown_table(pd.DataFrame([{"profile": f"`{name}`", "evaluation: episodes × seeds per task":
                                         f"{p.episodes}×{p.seeds}", "against the released settings": describe(p)}
                                        for name, p in PROFILES.items()]))


def measurements_table(csv: Path) -> str:
    """What was measured on the 2-core machine, each with the command that measures it (`measurements.csv`)."""
    return markdown_table(pd.read_csv(csv, dtype=str, keep_default_na=False))


README_TABLES: dict[str, tuple[str, Callable[[Path], str]]] = {
    "outcomes": ("leaderboard/figures/result_proportion_quick.csv", outcomes_table),
    "levers": ("benchmarks/results/quick_levers.csv", levers_table),
    "vor": ("tasks/vor/vor.csv", vor_table),
    "measurements": ("benchmarks/results/measurements.csv", measurements_table),
    "updates": ("benchmarks/results/curves", updates_table),
    "seeds": ("benchmarks/results/seeds", seeds_table),
    "scale": ("benchmarks/results/scale", scale_table),
    "phases": ("benchmarks/results/phases.csv", phases_table),
    "seed_grid": ("benchmarks/results/four_seeds.csv", seed_grid_table),
    "fit": ("benchmarks/results/fit", fit_table),
    "fit_weights": ("benchmarks/results/fit_weights", fit_table),
    "fit_recipe_seeds": ("benchmarks/results/fit_recipe", fit_seeds_table),
    "fit_recipe": ("benchmarks/results/fit_recipe", fit_table),
    "waypoint_offset": ("benchmarks/results/waypoint_offset", waypoint_offset_table),
    "standard_compute": ("leaderboard/results.csv", standard_compute_table),
    "standard_before": ("benchmarks/results/grid_standard_before_recipe/results.csv", standard_compute_table),
    "snapshot": ("leaderboard/results.csv", snapshot_table),
    "profiles": ("ota_skill/training/profiles.py", profiles_table),
}
"""Table name -> (its source file relative to the repository root, its builder)."""
BLOCK = re.compile(r"(<!-- table: (\w+)[^\n]*-->\n)(.*?)(<!-- end table -->)", re.S)
"""A generated table in a file of `cli.GENERATED_DOCS`: its opening marker (with the name), the table, the closing
marker."""


def readme_tables(readme: Path, root: Path) -> str:
    """The file's text with every generated table rebuilt from its source under `root` (the repository root)."""
    text = readme.read_text()
    names = [m.group(2) for m in BLOCK.finditer(text)]
    if unknown := sorted(set(names) - set(README_TABLES)):
        raise ValueError(f"{readme}: unknown generated tables {unknown}; known: {sorted(README_TABLES)}")

    def build(m: re.Match) -> str:
        source, builder = README_TABLES[m.group(2)]
        return f"{m.group(1)}{builder(root / source)}\n{m.group(4)}"

    return BLOCK.sub(build, text)


def write_readme(readme: Path, root: Path) -> list[str]:
    """Rebuild the file's generated tables in place; their names."""
    text = readme_tables(readme, root)
    atomic_write_text(readme, text)
    return [m.group(2) for m in BLOCK.finditer(text)]


def check_readme(readme: Path, root: Path) -> list[str]:
    """The generated tables whose committed text differs from what their files give."""
    fresh = {m.group(2): m.group(3) for m in BLOCK.finditer(readme_tables(readme, root))}
    return [name for m in BLOCK.finditer(readme.read_text()) if fresh[name := m.group(2)] != m.group(3)]

