"""A submission under the benchmark's protocol: validated first, isolated, with progress, resumable.

`evaluate_submission` runs `validate` on the tasks asked for (and stops on any problem), then per
task and seed index evaluates the `RemotePolicy` episode by episode with `ota_skill.evaluation.evaluator.run_episode`
on the seed set of `seeds` (public, or hidden with a salt), showing a progress bar of episodes and one
result line per task. After every episode the records so far are written to
``<runs>/submissions/<profile>/<run_id>.jsonl`` (`partial_path`); ``resume=True`` continues from there,
and `discard_partials` removes them once the rows are written. A seed index's run id hashes the
submission's `manifest.fingerprint` (manifest, code, weights), task, seed index, episodes, profile, seed
set and the evaluation code version. Any `SubmissionError` ends the evaluation before a row is returned. On
hidden seeds the policy process must run in its sandbox and may not be privileged (`remote.RemotePolicy`).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path

from tqdm import tqdm

from ota_skill import leaderboard
from ota_skill.evaluation import episodes as episode_files
from ota_skill.evaluation.metrics import EpisodeRecord, summarise
from ota_skill.names import TASKS
from ota_skill.submissions import seeds as seed_sets
from ota_skill.submissions.errors import SubmissionError
from ota_skill.submissions.manifest import HIDDEN_SUFFIX, Submission, fingerprint, read_manifest, unknown_tasks
from ota_skill.submissions.remote import Limits, RemotePolicy
from ota_skill.submissions.validate import validate
from ota_skill.versions import evaluation_version

PARTIAL_FOLDER = "submissions"
"""Folder below the runs root that holds the per-episode records of unfinished submission evaluations."""


def selected_tasks(sub: Submission, task_filter: list[str] | None) -> list[str]:
    """The tasks to evaluate: the declared ones, or those of `task_filter` (each known and declared)."""
    if task_filter is None:
        return list(sub.tasks)
    if problem := unknown_tasks(task_filter):
        raise SubmissionError(f"--tasks: {problem}")
    if undeclared := [t for t in task_filter if t not in sub.tasks]:
        raise SubmissionError(f"--tasks: submission {sub.name!r} does not declare {undeclared}; "
                              f"it declares {list(sub.tasks)}")
    return [t for t in TASKS if t in task_filter]


def run_id(sub: Submission, task: str, seed: int, episodes: int, profile: str, seed_set: str) -> str:
    """The run id of one seed index's evaluation of a submission."""
    blob = json.dumps([fingerprint(sub), task, seed, episodes, profile, seed_set, evaluation_version()])
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


def partial_path(runs_root: str | Path, profile: str, rid: str) -> Path:
    """Where the records of an unfinished evaluation of run id `rid` are kept."""
    return Path(runs_root) / PARTIAL_FOLDER / profile / f"{rid}.jsonl"


def _resumed(path: Path, rid: str, episodes: int) -> list[EpisodeRecord]:
    """The records an interrupted evaluation of `rid` left (none when there is no file)."""
    if not path.exists():
        return []
    context, records = episode_files.read_records(path)
    if context["run_id"] != rid or len(records) > episodes:
        raise SubmissionError(f"{path}: records of another evaluation; remove the file or run without --resume")
    return records


def evaluate_submission(folder: str | Path, profile: str, episodes: int, seeds: int, task_filter: list[str] | None,
                        videos_root: str | Path | None = None, *, runs_root: str | Path = "runs",
                        resume: bool = False, device: str = "", limits: Limits = Limits(),
                        envs: Mapping[str, object] | None = None) -> tuple[list[dict], list[dict], list]:
    """Rows, viewpoint rows and (records, camera set) per row of a submission under the benchmark protocol.

    `envs` maps a task to a built env to use (left open); the others are built and closed here. With
    `videos_root`, every episode is filmed into ``<videos_root>/videos/<profile>/<task>/<name>/seed<k>/``.
    One policy process serves the validation and every task.
    """
    sub = read_manifest(folder)
    task_names = selected_tasks(sub, task_filter)
    try:
        salt = seed_sets.hidden_salt()
    except ValueError as e:
        raise SubmissionError(str(e)) from None
    policy = RemotePolicy(sub, task_names[0], limits, hidden=salt is not None)
    try:
        report = validate(folder, task_names, limits, envs, policy)
        if not report.ok:
            raise SubmissionError("validation failed, nothing evaluated:\n" + report.text())
        return _evaluate(sub, policy, task_names, profile, episodes, seeds, salt, videos_root, runs_root, resume,
                         device, envs)
    finally:
        policy.close()


def _evaluate(sub: Submission, policy: RemotePolicy, task_names: list[str], profile: str, episodes: int, seeds: int,
              salt: str | None, videos_root, runs_root, resume: bool, device: str, envs) -> tuple[list, list, list]:
    """`evaluate_submission` after validation, with its policy process."""
    from ota_skill import tasks
    from ota_skill.evaluation.evaluator import run_episode
    seed_set = seed_sets.seed_set(salt)
    method = sub.name + (HIDDEN_SUFFIX if salt else "")
    notes = "; ".join(["privileged: reads the simulator"] * sub.privileged + [f"seeds: {seed_set}"])
    rows, views, recorded = [], [], []
    for task in task_names:
        env = (envs or {}).get(task)
        own = env is None
        env = env if not own else tasks.make(task, camera_set=sub.camera_set, render_backend="cpu")
        try:
            task_sr = []
            for seed in range(seeds):
                policy.retarget(task)
                policy.bind(env)
                rid = run_id(sub, task, seed, episodes, profile, seed_set)
                partial = partial_path(runs_root, profile, rid)
                records = _resumed(partial, rid, episodes) if resume else []
                env_seeds = seed_sets.episode_seeds(task, seed, episodes, salt)
                context = dict(method=method, task=task, seed=seed, submission=True, camera_set=sub.camera_set,
                               profile=profile, run_id=rid)
                for e in tqdm(range(len(records), episodes), initial=len(records), total=episodes, unit="episode",
                              desc=f"{sub.name} {task} seed{seed}", leave=False):
                    video = None
                    if videos_root is not None:
                        from ota_skill.evaluation.videos import EpisodeVideo, video_dir
                        video = EpisodeVideo(video_dir(videos_root, profile, task, method, seed)
                                             / f"episode{e:03d}_seed{env_seeds[e]}.mp4", task)
                    policy.episode = e - 1  # reset() starts episode e
                    records.append(run_episode(env, policy, env_seeds[e], video))
                    episode_files.write_records(partial, records, **context)
                key = dict(method=method, task=task, seed=seed, profile=profile, submission=True)
                rows.append(leaderboard.result_row(summarise(records), episodes=episodes, updates=0, demos=0,
                                                   device=device, run_id=rid, code_version=evaluation_version(),
                                                   notes=notes, **key))
                views += leaderboard.viewpoint_rows(records, **key)
                recorded.append((records, sub.camera_set))
                task_sr.append(rows[-1]["sr"])
            print(f"{sub.name} on {task}: SR {sum(task_sr) / len(task_sr):.2f} over {episodes} episode(s) x "
                  f"{seeds} seed(s), {seed_set} seeds", flush=True)
        finally:
            if own:
                env.close()
    return rows, views, recorded


def discard_partials(runs_root: str | Path, rows: list[dict]) -> None:
    """Remove the unfinished-evaluation records of rows now written."""
    for row in rows:
        partial_path(runs_root, row["profile"], row["run_id"]).unlink(missing_ok=True)
