"""The paper's evaluation metrics (Sec. VI) as pure functions over per-episode records.

An `EpisodeRecord` is what the evaluator keeps of one test episode; `summarise` turns one
seed's records into every metric, `aggregate` turns several seeds into mean and std.
Conventions shared by all metrics, where the paper leaves room:

- An episode has at most `MAX_STEPS` act steps. One step is an NBV move (observe) followed
  by an NBP action (act); `length` counts act steps taken.
- A failed episode (timeout or execution failure) is treated as if it had run all
  `MAX_STEPS` steps: EL counts it as `MAX_STEPS`, and the steps it did not take count as
  non-interactive for NI (and as no interaction for FI). The paper states this for EL only
  (Table II); we extend it to FI/NI so the three stay comparable, which also matches the
  paper's Random baseline (mostly execution failures, yet NI 9.49 of EL 9.72).
- "Interaction" at a step means a task object or joint moved beyond the task's interaction
  threshold during that act step (decided by the evaluator, stored in `interacted`).

Beyond the paper, `LOOKING` says what looking cost: camera travel on the viewpoint sphere, views
per episode and per success, and how much of its target the view an act step was chosen from showed.
"""
import functools
import math
from dataclasses import asdict, dataclass

from ota_skill.protocol import MAX_STEPS

ENDS: tuple[str, ...] = ("success", "timeout", "execution_failure")
"""How an episode ends: task solved; `MAX_STEPS` used up; an invalid action (the executor's `ik_failed` or
`out_of_workspace`; with the env's strict execution also `not_reached`)."""

EXECUTOR_STATUSES: tuple[str, ...] = ("reached", "ik_failed", "not_reached", "out_of_workspace")
"""Executor status per act step (`ota_skill.sim.Status`, lower-cased); `not_reached` (a motion blocked by
contact) is recorded, and the episode goes on unless the env executes strictly."""

METRICS: tuple[str, ...] = ("sr", "el", "ef", "to", "fi", "ni", "assig", "assig_max", "aiig", "aiig_max")
"""The paper's metrics, in its order: keys of `summarise` and the leaderboard's first metric columns."""

LOOKING: tuple[str, ...] = ("travel", "views", "views_per_success", "visibility")
"""What looking costs (not in the paper): further keys of `summarise` and leaderboard columns."""



@dataclass(frozen=True)
class EpisodeRecord:
    """What the evaluator keeps of one test episode; validated on construction."""

    success: bool
    """The task's success condition held at the end of the episode."""
    length: int
    """Act steps taken, 1..MAX_STEPS."""
    end: str
    """One of `ENDS`; `success` iff `success` is true."""
    statuses: tuple[str, ...]
    """Executor status (one of `EXECUTOR_STATUSES`) per act step."""
    interacted: tuple[bool, ...]
    """Per act step: a task object or joint moved beyond the task's interaction threshold."""
    entropy_before: tuple[float, ...] = ()
    """Per step: ROI occupancy entropy (mean bits per voxel) seen before the NBV move; empty when not measured."""
    entropy_after: tuple[float, ...] = ()
    """Per step: ROI occupancy entropy seen after the NBV move; empty exactly when `entropy_before` is."""
    entropy_initial: tuple[float, ...] = ()
    """Per step: entropy of that step's ROI seen from the episode's initial viewpoint; empty when not measured."""
    viewpoints: tuple[tuple[float, float], ...] = ()
    """Per step: chosen camera (theta, phi) in radians, world frame; empty for fixed cameras."""
    env_seed: int | None = None
    """The environment seed of the episode (`ota_skill.protocol.eval_seeds`); None when not recorded."""
    initial_viewpoint: tuple[float, ...] = ()
    """The camera (theta, phi) in radians at reset, where `camera_travel` starts; empty when not recorded."""
    targets: tuple[tuple[float, ...], ...] = ()
    """Per step: the gripper target sent to the env, [x, y, z (m), qw, qx, qy, qz, gripper_open], world frame."""
    position_errors: tuple[float, ...] = ()
    """Per step: distance (m) from the tool to its target after the act phase."""
    rotation_errors: tuple[float, ...] = ()
    """Per step: angle (rad) from the tool's orientation to its target's (or its symmetric twin's) after the act."""
    rewards: tuple[float, ...] = ()
    """Per step: the env's reward of the act phase (the task reward, 1 on success)."""
    waypoints: tuple[str, ...] = ()
    """Per step: the demo waypoint (`Keyframe.name`) the episode had not reached yet: its phase of the task."""
    target_objects: tuple[str, ...] = ()
    """Per step: the task object that waypoint acts on (`ota_skill.evaluation.visibility`); empty exactly when
    `waypoints` is."""
    visibility: tuple[float, ...] = ()
    """Per step: share of the target object's pixels visible in the view the act was chosen from, 0..1."""

    def __post_init__(self) -> None:
        for name in _PER_STEP + ("initial_viewpoint",):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        for name in ("viewpoints", "targets"):
            object.__setattr__(self, name, tuple(tuple(v) for v in getattr(self, name)))
        _validate(self)

    def to_dict(self) -> dict:
        """Plain JSON-ready dict (tuples become lists)."""
        d = asdict(self)
        for name in ("viewpoints", "targets"):
            d[name] = [list(v) for v in getattr(self, name)]
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    @classmethod
    def from_dict(cls, d: dict) -> "EpisodeRecord":
        """Inverse of `to_dict`; unknown or missing keys raise ValueError."""
        names = set(cls.__dataclass_fields__)
        if set(d) - names:
            raise ValueError(f"EpisodeRecord: unknown keys {sorted(set(d) - names)}")
        try:
            return cls(**d)
        except TypeError as e:
            raise ValueError(f"EpisodeRecord: {e}") from None


_PER_STEP = ("statuses", "interacted", "entropy_before", "entropy_after", "entropy_initial", "viewpoints",
             "targets", "position_errors", "rotation_errors", "rewards", "waypoints", "target_objects", "visibility")
"""`EpisodeRecord` fields with one entry per act step (or none, where not measured)."""


def _validate(r: EpisodeRecord) -> None:
    """Raise ValueError where a record is inconsistent."""
    def fail(msg: str) -> None:
        raise ValueError(f"EpisodeRecord: {msg}")

    if not isinstance(r.success, bool):
        fail(f"success must be a bool, got {r.success!r}")
    if isinstance(r.length, bool) or not isinstance(r.length, int) or not 1 <= r.length <= MAX_STEPS:
        fail(f"length must be an int in 1..{MAX_STEPS}, got {r.length!r}")
    if r.end not in ENDS:
        fail(f"end must be one of {ENDS}, got {r.end!r}")
    if r.success != (r.end == "success"):
        fail(f"success={r.success} contradicts end={r.end!r}")
    if r.end == "timeout" and r.length != MAX_STEPS:
        fail(f"a timeout uses all {MAX_STEPS} steps, got length {r.length}")
    for name in ("statuses", "interacted"):
        if len(getattr(r, name)) != r.length:
            fail(f"{name} has {len(getattr(r, name))} entries for length {r.length}")
    for name in _PER_STEP[2:]:
        if len(getattr(r, name)) not in (0, r.length):
            fail(f"{name} has {len(getattr(r, name))} entries; expected 0 or length {r.length}")
    if bool(r.entropy_before) != bool(r.entropy_after):
        fail("entropy_before and entropy_after must both be given or both be empty")
    if bad := [s for s in r.statuses if s not in EXECUTOR_STATUSES]:
        fail(f"unknown executor status {bad[0]!r}; expected one of {EXECUTOR_STATUSES}")
    if r.end == "execution_failure" and r.statuses[-1] == "reached":
        fail("an execution failure must end on a failed executor status")
    if any(not isinstance(x, bool) for x in r.interacted):
        fail("interacted must hold bools")
    for name in ("entropy_before", "entropy_after", "entropy_initial"):
        if any(not _finite(x) for x in getattr(r, name)):
            fail(f"{name} must hold finite numbers")
    if any(len(v) != 2 or not all(_finite(x) for x in v) for v in r.viewpoints):
        fail("viewpoints must be finite (theta, phi) pairs")
    if r.env_seed is not None and (isinstance(r.env_seed, bool) or not isinstance(r.env_seed, int) or r.env_seed < 0):
        fail(f"env_seed must be None or an int >= 0, got {r.env_seed!r}")
    if r.initial_viewpoint and (len(r.initial_viewpoint) != 2 or not all(map(_finite, r.initial_viewpoint))):
        fail(f"initial_viewpoint must be empty or a finite (theta, phi) pair, got {r.initial_viewpoint!r}")
    if r.initial_viewpoint and not r.viewpoints:
        fail("initial_viewpoint is given but no viewpoints: a fixed camera has neither")
    if any(len(t) != 8 or not all(_finite(x) for x in t) for t in r.targets):
        fail("targets must be finite 8-vectors [x, y, z, qw, qx, qy, qz, gripper_open]")
    for name in ("position_errors", "rotation_errors"):
        if any(not _finite(x) or x < 0 for x in getattr(r, name)):
            fail(f"{name} must hold finite numbers >= 0")
    if any(not _finite(x) for x in r.rewards):
        fail("rewards must hold finite numbers")
    for name in ("waypoints", "target_objects"):
        if any(not isinstance(x, str) or not x for x in getattr(r, name)):
            fail(f"{name} must hold non-empty names")
    if bool(r.waypoints) != bool(r.target_objects):
        fail("waypoints and target_objects must both be given or both be empty")
    if any(not _finite(x) or not 0 <= x <= 1 for x in r.visibility):
        fail("visibility must hold shares in [0, 1]")


def _finite(x: object) -> bool:
    """A real, finite number (not a bool)."""
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _mean(values: list[float]) -> float:
    """Mean over episodes; an empty episode list is an error."""
    if not values:
        raise ValueError("no episode records")
    return sum(values) / len(values)


def _episode_gains(records: list[EpisodeRecord], reference: str) -> list[float] | None:
    """Per episode, sum_t (reference - entropy_after); None when no record measured `reference`."""
    if not records:
        raise ValueError("no episode records")
    measured = [bool(getattr(r, reference)) and bool(r.entropy_after) for r in records]
    if not any(measured):
        return None
    if not all(measured):
        raise ValueError(f"{reference}/entropy_after measured in some episodes but not others")
    return [sum(a - b for a, b in zip(getattr(r, reference), r.entropy_after)) for r in records]


def assig(records: list[EpisodeRecord]) -> float:
    """ASSIG, paper Eq. (ASSIG): (1/L) sum_l sum_t dE^{l,t}, dE = entropy_before - entropy_after.

    As the equation is written: summed over an episode's steps t (those taken, t = 0..length-1;
    the paper's upper bound T is the episode length), averaged over the L episodes; a failed
    episode contributes only the steps it took. dE is Eq. (voxel_entropy): the drop in mean
    per-voxel ROI occupancy entropy (bits) across the NBV move of step t. The name ("average
    single step") suggests a per-step mean instead; we follow the equation. NaN when the
    episodes carry no entropies; for a fixed camera the evaluator records before == after,
    which gives the paper's 0.
    """
    return _mean_or_nan(episode_values("assig", records))


def assig_max(records: list[EpisodeRecord]) -> float:
    """Largest single-episode term of ASSIG (our reading of Table III's "max"); NaN when unmeasured."""
    gains = episode_values("assig", records)
    return math.nan if gains is None else max(gains)


def aiig(records: list[EpisodeRecord]) -> float:
    """AIIG, paper Eq. (AIIG): (1/L) sum_l sum_t dE_init^{l,t}, dE_init = entropy_initial - entropy_after.

    The paper names dE_init ("improvement relative to the initial viewpoint") without defining
    it; our interpretation: the ROI of step t is scored from the episode's initial viewpoint
    and from the viewpoint chosen at step t, and the drop is summed over the steps taken and
    averaged over episodes, like ASSIG. NaN when `entropy_initial` was not measured (the
    paper's N/A for the wrist and multi-camera methods).
    """
    return _mean_or_nan(episode_values("aiig", records))


def aiig_max(records: list[EpisodeRecord]) -> float:
    """Largest single-episode term of AIIG (our reading of Table III's "max"); NaN when unmeasured."""
    gains = episode_values("aiig", records)
    return math.nan if gains is None else max(gains)


def great_circle(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Angle (rad) between two viewpoints (theta from +z, phi from +x; radians) seen from the sphere's centre."""
    def unit(v: tuple[float, float]) -> tuple[float, float, float]:
        return math.sin(v[0]) * math.cos(v[1]), math.sin(v[0]) * math.sin(v[1]), math.cos(v[0])
    u, w = unit(a), unit(b)
    cross = (u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0])
    return math.atan2(math.hypot(*cross), sum(x * y for x, y in zip(u, w)))


def camera_travel(records: list[EpisodeRecord]) -> float:
    """Mean camera travel per episode (deg of arc on the viewpoint sphere; times its radius: metres).

    The great-circle path through the episode's viewpoints in order, from `initial_viewpoint` where
    recorded (the reset view; the paper grid's theta 35, phi 0 deg) or else from the first chosen one.
    NaN for fixed cameras (no viewpoints; the wrist camera's motion with the arm is not counted).
    """
    return _mean_or_nan(episode_values("travel", records))


def views(records: list[EpisodeRecord]) -> float:
    """Views per episode: one per act step taken (the active camera's chosen view, or the fixed cameras' images)."""
    return _mean(episode_values("views", records))


def views_per_success(records: list[EpisodeRecord]) -> float:
    """Views spent per success: all episodes' views (`views`) over their successes; NaN without a success."""
    successes = sum(r.success for r in records)
    return sum(episode_values("views", records)) / successes if successes else math.nan


def target_visibility(records: list[EpisodeRecord]) -> float:
    """Mean over episodes of the mean `visibility` of their act steps (1: every target in full view); NaN unmeasured."""
    return _mean_or_nan(episode_values("visibility", records))


def episode_values(metric: str, records: list[EpisodeRecord]) -> list[float] | None:
    """Per episode, the term whose mean over episodes is `metric` (one of `EPISODE_METRICS`); None if unmeasured.

    The inputs of the leaderboard's bootstrap intervals: every metric but the maxima and
    `views_per_success` (a ratio) is such a mean.
    """
    records = list(records)
    if not records:
        raise ValueError("no episode records")
    if metric in ("assig", "aiig"):
        return _episode_gains(records, "entropy_before" if metric == "assig" else "entropy_initial")
    if metric in ("travel", "visibility"):
        field = "viewpoints" if metric == "travel" else "visibility"
        measured = [bool(getattr(r, field)) for r in records]
        if not any(measured):
            return None
        if not all(measured):
            raise ValueError(f"{field} recorded in some episodes but not others")
        if metric == "visibility":
            return [sum(r.visibility) / len(r.visibility) for r in records]
        paths = [(r.initial_viewpoint,) * bool(r.initial_viewpoint) + r.viewpoints for r in records]
        return [math.degrees(sum(great_circle(a, b) for a, b in zip(p, p[1:]))) for p in paths]
    terms = {
        "sr": lambda r: float(r.success),  # SR: the episode succeeds
        "el": lambda r: float(r.length if r.success else MAX_STEPS),  # EL: act steps, a failure counting MAX_STEPS
        "ef": lambda r: float(r.end == "execution_failure"),  # EF: ended by an invalid action
        "to": lambda r: float(r.end == "timeout"),  # TO: used all MAX_STEPS steps without success
        # FI: 1-based index of the first interacting step, MAX_STEPS when none interacted
        "fi": lambda r: float(r.interacted.index(True) + 1 if any(r.interacted) else MAX_STEPS),
        # NI: non-interactive steps, a failed episode's untaken steps counting as such
        "ni": lambda r: float(r.interacted.count(False) + (0 if r.success else MAX_STEPS - r.length)),
        "views": lambda r: float(r.length),  # one view per act step taken
    }
    if metric not in terms:
        raise ValueError(f"{metric!r} is not a per-episode mean; use one of {EPISODE_METRICS}")
    return [terms[metric](r) for r in records]


EPISODE_METRICS: tuple[str, ...] = ("sr", "el", "ef", "to", "fi", "ni", "assig", "aiig", "travel", "views",
                                    "visibility")
"""Metrics that are a mean over episodes of a per-episode term (`episode_values`)."""


def _mean_of(metric: str, records: list[EpisodeRecord]) -> float:
    """The mean over episodes of `metric`'s per-episode term (`episode_values`): SR, EL, EF, TO, FI, NI (paper
    Tables I-II)."""
    return _mean(episode_values(metric, records))


def _mean_or_nan(values: list[float] | None) -> float:
    """Mean over episodes, NaN when the quantity was not measured (None)."""
    return math.nan if values is None else _mean(values)


_METRIC_FUNCTIONS = {**{m: functools.partial(_mean_of, m) for m in ("sr", "el", "ef", "to", "fi", "ni")},
                     "assig": assig, "assig_max": assig_max, "aiig": aiig, "aiig_max": aiig_max,
                     "travel": camera_travel, "views": views, "views_per_success": views_per_success,
                     "visibility": target_visibility}


def summarise(records: list[EpisodeRecord]) -> dict[str, float]:
    """Every metric of `METRICS` and `LOOKING` over one seed's episodes."""
    records = list(records)
    if not all(isinstance(r, EpisodeRecord) for r in records):
        raise ValueError("summarise expects EpisodeRecord objects")
    return {name: f(records) for name, f in _METRIC_FUNCTIONS.items()}


def aggregate(per_seed: list[dict[str, float]]) -> dict[str, dict[str, float]]:
    """Mean and population std (ddof 0) over seeds of each metric of `METRICS`: {metric: {"mean", "std"}}."""
    if not per_seed:
        raise ValueError("aggregate needs at least one seed")
    if missing := [m for m in METRICS if any(m not in s for s in per_seed)]:
        raise ValueError(f"aggregate: seed summaries lack {missing}")
    out = {}
    for m in METRICS:
        xs = [float(s[m]) for s in per_seed]
        mean = sum(xs) / len(xs)
        out[m] = {"mean": mean, "std": math.sqrt(sum((x - mean) ** 2 for x in xs) / len(xs))}
    return out
