# After "Submission check": one comment on the pull request with its report (updated on each run) and the label
# submission-valid or submission-invalid. Checks out no code of the pull request: the report comes as an artifact
# and scripts/comment_submission.sh, from the default branch, reads it as data.
name: Submission comment
on:
  workflow_run:
    workflows: ["Submission check"]
    types: [completed]
permissions:
  contents: read
  actions: read
  issues: write
  pull-requests: write
jobs:
  comment:
    if: github.event.workflow_run.event == 'pull_request'
    runs-on: ubuntu-latest
    timeout-minutes: 10
    steps:
      - uses: actions/checkout@v6
        with:
          ref: ${{ github.event.repository.default_branch }}
          persist-credentials: false
      - uses: actions/download-artifact@v7
        with:
          name: submission-report
          path: report
          run-id: ${{ github.event.workflow_run.id }}
          github-token: ${{ github.token }}
      - env:
          GH_TOKEN: ${{ github.token }}
          GH_REPO: ${{ github.repository }}
        run: bash scripts/comment_submission.sh report
