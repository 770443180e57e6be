"""The benchmark's task and method names, the tasks' gymnasium ids and the run directories' layout, in one place;
every other module imports them."""
from itertools import combinations
from pathlib import Path

TASKS: tuple[str, ...] = (
    "basketball_in_hoop",
    "meat_off_grill",
    "meat_on_grill",
    "open_drawer",
    "press_switch",
    "put_rubbish_in_bin",
    "take_money_out_safe",
    "unplug_charger",
)
"""The paper's eight viewpoint-constrained RLBench tasks, in the paper's column order."""

METHODS: tuple[str, ...] = (
    "c2f_wrist",
    "c2f_overhead",
    "c2f_front",
    "c2f_front_wrist",
    "random_active",
    "bc_active",
    "ours",
    "oracle",
)
"""The compared methods (one config each in `baselines/`), in the paper's row order."""

ABLATION_COMPONENTS: tuple[str, ...] = ("align", "aug", "aux")
"""OTA's three strategies: viewpoint-centric voxel alignment, viewpoint-aware demo augmentation,
task-agnostic auxiliary rewards (paper Sec. IV.B-D)."""

ABLATIONS: dict[str, tuple[bool, bool, bool]] = {
    "ours_no_" + "_".join(removed): tuple(c not in removed for c in ABLATION_COMPONENTS)
    for k in range(1, len(ABLATION_COMPONENTS) + 1)
    for removed in combinations(ABLATION_COMPONENTS, k)
}
"""Ablated OTA variants, `ours_no_<removed components joined by _>` (e.g. `ours_no_align_aux`)
-> (align, aug, aux) flags; `ours_no_align_aug_aux` turns all three off."""

DEMO_VARIANTS: dict[str, int] = {"ours_demos0": 0, "ours_demos15": 15, "ours": 30}
"""OTA trained with fewer demonstrations -> demo count (`ours` is the default, 30)."""

KNOWN_METHODS: tuple[str, ...] = METHODS + tuple(ABLATIONS) + tuple(m for m in DEMO_VARIANTS if m not in METHODS)
"""Every method name the project's own runs may use (community submissions pick their own)."""

paper_name: dict[str, str] = {
    "c2f_wrist": "C2F (wrist)",
    "c2f_overhead": "C2F (overhead)",
    "c2f_front": "C2F (front)",
    "c2f_front_wrist": "C2F (f+w)",
    "random_active": "Random (active)",
    "bc_active": "BC (active)",
    "ours": "Ours (active)",
    "oracle": "Oracle (full views)",
    "ours_demos0": "Ours, 0 demos",
    "ours_demos15": "Ours, 15 demos",
    **{m: "Ours without " + " + ".join(c for c, on in zip(ABLATION_COMPONENTS, flags) if not on)
       for m, flags in ABLATIONS.items()},
}
"""Display name of each known method, as the paper's tables write it."""

TASK_TITLES: dict[str, str] = {t: t.replace("_", " ").title() for t in TASKS}
"""Column title of each task (e.g. `Meat Off Grill`)."""


def env_id_of(task: str) -> str:
    """The registered id of a task name: ``OTA-<CamelCaseName>-v1``."""
    return "OTA-" + "".join(word.capitalize() for word in task.split("_")) + "-v1"


ENV_IDS: dict[str, str] = {task: env_id_of(task) for task in TASKS}
"""Task name -> gymnasium id (`ota_skill.registration` registers them on ``import ota_skill``, `ota_skill.tasks`
with ManiSkill)."""


RUNS_ROOT = Path("runs")
"""Where training runs go unless told otherwise (``--runs`` of the bench, ``--run-dir`` of train)."""
RUN_LAYOUT = "<profile>/<task>/<method>/seed<k>"
"""A training run's directory under its root, in words (`run_dir`); help texts and the docs cite it."""


def run_dir(root: str | Path, profile: str, task: str, method: str, seed: int) -> Path:
    """The directory of one training run under `root`: ``<root>/<profile>/<task>/<method>/seed<k>`` (`RUN_LAYOUT`),
    the same for ``train``, the bench grid, ``evaluate --run`` and ``submissions export``."""
    return Path(root) / profile / task / method / f"seed{seed}"
