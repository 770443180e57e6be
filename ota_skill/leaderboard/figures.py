"""The figures of `LEADERBOARD.md`, each PNG with the data it plots beside it (`figures/<name>.csv`): result
proportions, chosen viewpoints, what looking costs, SR against updates."""
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ota_skill.evaluation.metrics import EpisodeRecord, episode_values
from ota_skill.leaderboard.display import method_label, present_runs
from ota_skill.leaderboard.schema import PROFILES
from ota_skill.names import KNOWN_METHODS, METHODS, TASK_TITLES
from ota_skill.utils.files import atomic_write, atomic_write_text

FIGURE_PREFIXES = ("result_proportion_", "viewpoints_", "looking_", "compute")
"""Names of the generated figures; `render` removes files of these names that it no longer generates."""
FIGURE_TOLERANCE = 5.0
"""RMS difference (grey levels, 0-255; matplotlib's `compare_images`) under which `check` takes a committed PNG
for its regeneration. The data behind each figure (`figures/*.csv`) is compared exactly; the tolerance leaves
room for another matplotlib or FreeType drawing the same data a little differently."""
COMPUTE_DODGE = 1.04
"""Factor between neighbouring methods' update counts in the compute figure (the data keeps the true counts)."""


def _save(fig: Figure, path: Path, data: pd.DataFrame) -> None:
    """Save a figure as PNG without version metadata (the same data gives the same bytes) and its data as CSV."""
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=120, bbox_inches="tight",
                                             metadata={"Software": None}))
    atomic_write_text(path.with_suffix(".csv"), data.to_csv(index=False, float_format="%.6g", lineterminator="\n"))


def proportion_figure(df: pd.DataFrame, profile: str, path: Path) -> None:
    """Stacked bars of success / timeout / execution failure per method (paper Fig. rollout a)."""
    runs = present_runs(df, KNOWN_METHODS, with_submissions=True)
    shares = [df[(df.method == m) & (df.submission == s)].groupby("task")[["sr", "to", "ef"]].mean().mean()
              for m, s in runs]
    fig = Figure(figsize=(max(4.0, 0.9 * len(runs)), 3.5))
    ax = fig.add_subplot()
    x, bottom = np.arange(len(runs)), np.zeros(len(runs))
    parts = (("sr", "success", "tab:green"), ("to", "timeout", "tab:orange"), ("ef", "execution failure", "tab:red"))
    for key, label, color in parts:
        values = np.array([s[key] for s in shares])
        ax.bar(x, values, bottom=bottom, label=label, color=color)
        bottom += values
    ax.set_xticks(x, [method_label(m, s) for m, s in runs], rotation=45, ha="right")
    ax.set(ylabel="share of test episodes", ylim=(0, 1), title=f"Result proportion (profile {profile})")
    ax.legend(loc="upper left", bbox_to_anchor=(1, 1))
    data = pd.DataFrame({"method": [method_label(m, s) for m, s in runs],
                         **{label: [s[key] for s in shares] for key, label, _ in parts}})
    _save(fig, path, data)


def viewpoint_figure(vp: pd.DataFrame, task: str, profile: str, path: Path) -> None:
    """theta/phi of the viewpoints chosen in successful episodes, per method (paper Fig. rollout b)."""
    fig = Figure(figsize=(5, 3.5))
    ax = fig.add_subplot()
    markers = "^os*Dv<>ph"
    data = []
    for i, ((method, sub), rows) in enumerate(vp[vp.success].groupby(["method", "submission"])):
        ax.scatter(np.degrees(rows.phi), np.degrees(rows.theta), s=14, alpha=0.6, marker=markers[i % len(markers)],
                   label=method_label(method, sub))
        data.append(pd.DataFrame({"method": method_label(method, sub), "phi_deg": np.degrees(rows.phi.to_numpy()),
                                  "theta_deg": np.degrees(rows.theta.to_numpy())}))
    ax.set(xlabel="phi (deg)", ylabel="theta (deg)", xlim=(-180, 180), ylim=(0, 90),
           title=f"Viewpoints, {TASK_TITLES[task]} (profile {profile}, successful episodes)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", bbox_to_anchor=(1, 1))
    _save(fig, path, pd.concat(data) if data else pd.DataFrame(columns=["method", "phi_deg", "theta_deg"]))


def looking_figure(df: pd.DataFrame, records: dict[str, list[EpisodeRecord]], profile: str, path: Path) -> bool:
    """Box plots from the per-episode records: camera travel per episode and target visibility per act step,
    per method (all tasks pooled); False (nothing drawn) when no row of `df` has records."""
    series = []
    for method, sub in present_runs(df, KNOWN_METHODS, with_submissions=True):
        rows = df[(df.method == method) & (df.submission == sub) & df.run_id.isin(records)]
        recs = [r for run_id in rows.run_id for r in records[run_id]]
        if recs:
            travel = episode_values("travel", recs) if all(r.viewpoints for r in recs) else []
            series.append((method_label(method, sub), travel, [v for r in recs for v in r.visibility]))
    if not series:
        return False
    fig = Figure(figsize=(max(6.0, 1.1 * len(series)), 6.5))
    top, bottom = fig.subplots(2, 1, sharex=True)
    labels = [s[0] for s in series]
    for ax, k, ylabel in ((top, 1, "camera travel per episode (deg)"), (bottom, 2, "target visibility per act step")):
        ax.boxplot([s[k] if len(s[k]) else [np.nan] for s in series], tick_labels=labels)
        ax.set_ylabel(ylabel)
    bottom.set_ylim(-0.05, 1.05)
    bottom.tick_params(axis="x", labelrotation=45)
    top.set_title(f"What looking costs (profile {profile}; all tasks' episodes with records)")
    data = pd.DataFrame([(label, q, v) for label, travel, vis in series
                         for q, values in (("travel", travel), ("visibility", vis)) for v in values],
                        columns=["method", "quantity", "value"])
    _save(fig, path, data)
    return True



def compute_figure(points: pd.DataFrame, path: Path) -> None:
    """Mean SR over tasks against training updates (log scale) per method and profile, with 95% intervals, each
    method's points moved by a factor `COMPUTE_DODGE` per method along the axis so that their bars stand side by
    side; the paper's value at its updates as a star in the method's colour (`compute.compute_points`)."""
    fig = Figure(figsize=(7.5, 4.5))
    ax = fig.add_subplot()
    colours = {m: f"C{i}" for i, m in enumerate(METHODS)}
    measured = points[points.source == "measured"]
    present = [p for p in PROFILES if p in set(measured.profile)]
    styles = {p: ("-", "--", ":", "-.")[i % 4] for i, p in enumerate(present)}
    for (method, profile), g in measured.groupby(["method", "profile"], sort=False):
        g = g.sort_values("updates")
        low, high = (g.sr - g.low).fillna(0).clip(lower=0), (g.high - g.sr).fillna(0).clip(lower=0)
        dodge = COMPUTE_DODGE ** (METHODS.index(method) - (len(METHODS) - 1) / 2)  # side by side at one count
        ax.errorbar(g.updates * dodge, g.sr, yerr=[low, high], color=colours[method], linestyle=styles[profile],
                    marker="o", markersize=4, capsize=3, label=f"{method_label(method, False)} ({profile})")
    for p in points[points.source == "paper"].itertuples():
        ax.plot([p.updates], [p.sr], marker="*", markersize=11, color=colours[p.method], linestyle="none")
    ax.set_xscale("log")
    ax.set(xlabel="training updates (log scale)", ylabel="mean SR over tasks", ylim=(-0.02, 1.02),
           title="SR against updates (95% intervals); ★ the paper at its 40,000 updates")
    ax.legend(loc="upper left", bbox_to_anchor=(1, 1), fontsize=8)
    _save(fig, path, points)
