#!/usr/bin/env bash
# A maintainer's evaluation of a submission on the hidden seed set (.github/workflows/hidden-seeds.yml): the
# profile's full protocol through `ota-bench --submission` (rows marked .hidden, the policy in its sandbox), then
# LEADERBOARD.md, its figures and the docs' tables regenerated. The salt comes from OTA_HIDDEN_SEED_SALT only.
# Usage: OTA_HIDDEN_SEED_SALT=... bash scripts/evaluate_hidden.sh NAME [PROFILE]     (PROFILE default: quick)
set -euo pipefail
cd "$(dirname "$0")/.."
name=${1:?usage: evaluate_hidden.sh NAME [PROFILE]}
profile=${2:-quick}
PY=${PYTHON:-python3}
[[ $name =~ ^[A-Za-z0-9_][A-Za-z0-9_.-]*$ ]] || { echo "evaluate_hidden: bad submission name: $name" >&2; exit 2; }
folder=leaderboard/submissions/$name
[ -f "$folder/submission.json" ] || { echo "evaluate_hidden: no $folder/submission.json" >&2; exit 2; }
[ -n "${OTA_HIDDEN_SEED_SALT:-}" ] || { echo "evaluate_hidden: OTA_HIDDEN_SEED_SALT is not set" >&2; exit 2; }
"$PY" -m ota_skill.bench --submission "$folder" --profile "$profile"
"$PY" -m ota_skill.leaderboard
"$PY" -m ota_skill.leaderboard --readme
