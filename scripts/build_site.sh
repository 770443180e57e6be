#!/usr/bin/env bash
# The leaderboard's website as .github/workflows/pages.yml publishes it: the committed tables checked against the
# committed data first (a stale LEADERBOARD.md fails here, not on the site), then `ota-leaderboard --site OUT`.
# Usage: bash scripts/build_site.sh OUT       (after scripts/setup.sh; open OUT/index.html)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: build_site.sh OUT}
PY=${PYTHON:-python3}
"$PY" -m ota_skill.leaderboard --check
"$PY" -m ota_skill.leaderboard --site "$out"
