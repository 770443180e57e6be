#!/usr/bin/env bash
# A pull request's check of the submissions it adds or changes (.github/workflows/submission.yml runs this; so does
# tests/test_pr_checks.py, on the committed examples and a broken copy): for each folder, `ota-submissions report`
# (`ota-submissions validate`'s checks, then one episode per declared task through the isolated policy process, on
# the public seeds) into OUT/<name>.md; all of them in OUT/report.md, and OUT/verdict: valid, or invalid where any
# report is. Nothing under leaderboard/ is written.
# Usage: bash scripts/check_submissions.sh OUT [FOLDER...]
#   no FOLDER: the folders under leaderboard/submissions/ that the commits since $BASE (default origin/main) change
# Exits 0 where every report is valid (or no folder changed), 1 otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."

PY=${PYTHON:-python3}
out=${1:?usage: check_submissions.sh OUT [FOLDER...]}
shift
mkdir -p "$out"
if [ $# -gt 0 ]; then
  folders=("$@")
else
  mapfile -t folders < <(git diff --name-only "${BASE:-origin/main}...HEAD" -- leaderboard/submissions/ |
                         cut -d/ -f1-3 | sort -u)
fi

verdict=valid
: > "$out/report.md"
for folder in "${folders[@]}"; do
  folder=${folder%/}
  name=$(basename "$folder")
  if [ ! -d "$folder" ]; then
    printf '## Submission `%s`: removed\n\nThe pull request removes this folder; nothing to check.\n\n' "$name" >> "$out/report.md"
    continue
  fi
  echo "check_submissions: $folder" >&2
  rm -f "$out/$name.md"
  # public seeds only: a maintainer's hidden-seed salt never reaches a pull request's check
  if ! env -u OTA_HIDDEN_SEED_SALT "$PY" -m ota_skill.submissions report "$folder" --out "$out/$name.md"; then
    verdict=invalid
  fi
  if [ ! -s "$out/$name.md" ]; then  # the command itself failed (a usage error, a crash): its log says why
    printf '## Submission `%s`: invalid\n\n`ota-submissions report` stopped before writing a report; the job log says why.\n' \
      "$name" > "$out/$name.md"
  fi
  cat "$out/$name.md" >> "$out/report.md"
  echo >> "$out/report.md"
done
[ ${#folders[@]} -gt 0 ] || echo "No submission folder under leaderboard/submissions/ changed." > "$out/report.md"
echo "$verdict" > "$out/verdict"
echo "check_submissions: $verdict (${#folders[@]} folder(s)); report in $out/report.md" >&2
[ "$verdict" = valid ]
