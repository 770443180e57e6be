#!/usr/bin/env bash
# After a pull request's submission check (.github/workflows/submission-comment.yml): posts its report as one comment
# on the pull request, updated in place on later runs (found by MARKER), and sets the label submission-valid or
# submission-invalid. DIR is the check's artifact (report.md, verdict, pr-number), read as data: whatever the pull
# request wrote there, the number must be digits and the verdict one of the two words.
# Usage: GH_TOKEN=... GH_REPO=owner/name bash scripts/comment_submission.sh DIR        (needs the gh command)
set -euo pipefail
dir=${1:?usage: comment_submission.sh DIR}
GH=${GH:-gh}
MARKER="<!-- ota-submission-report -->"
LIMIT=60000   # a comment holds 65,536 characters

pr=$(head -c 20 "$dir/pr-number" | tr -d '[:space:]')
[[ $pr =~ ^[0-9]+$ ]] || { echo "comment_submission: pr-number is not a number" >&2; exit 1; }
verdict=$(head -c 20 "$dir/verdict" 2>/dev/null | tr -d '[:space:]' || true)
[[ $verdict == valid ]] || verdict=invalid

body=$(mktemp)
trap 'rm -f "$body"' EXIT
{
  echo "$MARKER"
  if [ -f "$dir/report.md" ]; then
    head -c "$LIMIT" "$dir/report.md"
    [ "$(wc -c < "$dir/report.md")" -le "$LIMIT" ] || printf '\n\n(cut: the whole report is the run'"'"'s artifact)\n'
  else
    echo "The submission check wrote no report; its run's log says why."
  fi
} > "$body"

existing=$("$GH" api "repos/$GH_REPO/issues/$pr/comments" --paginate \
  --jq ".[] | select(.body | startswith(\"$MARKER\")) | .id" | head -n 1)
if [ -n "$existing" ]; then
  "$GH" api -X PATCH "repos/$GH_REPO/issues/comments/$existing" -F "body=@$body" > /dev/null
else
  "$GH" api -X POST "repos/$GH_REPO/issues/$pr/comments" -F "body=@$body" > /dev/null
fi

other=$([ "$verdict" = valid ] && echo invalid || echo valid)
for label in valid:2da44e invalid:d1242f; do  # both exist before one is removed
  "$GH" label create "submission-${label%:*}" --repo "$GH_REPO" --force --color "${label#*:}" \
    --description "the submission check's verdict" > /dev/null
done
"$GH" pr edit "$pr" --repo "$GH_REPO" --add-label "submission-$verdict" --remove-label "submission-$other"
echo "comment_submission: #$pr $verdict"
