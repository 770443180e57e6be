# A pull request that adds or changes leaderboard/submissions/<name>/: each changed folder validated and run for one
# episode per declared task through the isolated policy process (scripts/check_submissions.sh), the Markdown report
# to the job summary and as an artifact. Read-only, no secrets: submission-comment.yml posts the report.
name: Submission check
on:
  pull_request:
    paths:
      - "leaderboard/submissions/**"
permissions:
  contents: read
jobs:
  check:
    runs-on: ubuntu-latest
    container: python:3.11-bookworm
    timeout-minutes: 60
    steps:
      - uses: actions/checkout@v6
        with:
          fetch-depth: 0
          persist-credentials: false
      - run: bash scripts/setup.sh
      - name: Check the changed submissions
        env:
          BASE: ${{ github.event.pull_request.base.sha }}
        run: bash scripts/check_submissions.sh reports
      - name: Report to the job summary
        if: always()
        env:
          PR_NUMBER: ${{ github.event.pull_request.number }}
        run: |
          mkdir -p reports
          echo "$PR_NUMBER" > reports/pr-number
          cat reports/report.md >> "$GITHUB_STEP_SUMMARY" || echo "No report was written; the log says why." >> "$GITHUB_STEP_SUMMARY"
      - if: always()
        uses: actions/upload-artifact@v6
        with:
          name: submission-report
          path: reports/
          retention-days: 30
