"""The leaderboard's submissions section: what each submission with rows says about itself, from the metadata of its
manifest (`ota_skill.submissions.manifest.METADATA`: paper, code, demos used, training budget, compute, licence) in
``submissions/<name>/submission.json`` beside ``results.csv``."""
import json
from pathlib import Path

import pandas as pd

from ota_skill.leaderboard.display import SUBMISSION_MARK, markdown_table
from ota_skill.submissions.manifest import HIDDEN_SUFFIX, MANIFEST, METADATA

SUBMISSIONS_DIR = "submissions"
"""The folder beside ``results.csv`` that holds the submissions' folders, one per name."""
MISSING = "–"
"""A field the manifest leaves out."""


def _cell(value) -> str:
    """A manifest value as a table cell."""
    text = ", ".join(map(str, value)) if isinstance(value, list) else str(value)
    return text.replace("\n", " ") or MISSING  # markdown_table escapes "|"


def submissions_section(df: pd.DataFrame, results_csv: Path) -> str | None:
    """The markdown of the section, one row per submission in `df` (its hidden rows under the same name), or None
    when `df` has no submission."""
    names = sorted({m.removesuffix(HIDDEN_SUFFIX) for m in df[df.submission].method})
    if not names:
        return None
    folder = Path(results_csv).parent / SUBMISSIONS_DIR
    rows = []
    for name in names:
        path = folder / name / MANIFEST
        data = json.loads(path.read_text()) if path.is_file() else {}
        rows.append({"Submission": f"{name} {SUBMISSION_MARK}", "Authors": _cell(data.get("authors", MISSING)),
                     **{key.replace("_", " ").capitalize(): _cell(data.get(key, MISSING)) for key in METADATA}})
    return (f"## Submissions\n\nWhat each submission's manifest (`{SUBMISSIONS_DIR}/<name>/{MANIFEST}`) says about "
            f"it: its optional metadata fields (`ota_skill.submissions.manifest.METADATA`); {MISSING} where it says "
            f"nothing or has no folder there.\n\n{markdown_table(pd.DataFrame(rows))}")
