# A maintainer's run: a submission already on the default branch evaluated under a profile's full protocol on the
# hidden seed set (the salt from the OTA_HIDDEN_SEED_SALT secret of the hidden-seeds environment), the leaderboard
# regenerated, and a pull request opened with its rows (scripts/evaluate_hidden.sh, scripts/open_results_pr.sh).
name: Evaluate on hidden seeds
on:
  workflow_dispatch:
    inputs:
      submission:
        description: "the submission's folder name under leaderboard/submissions/"
        required: true
        type: string
      profile:
        description: "the protocol (episodes and seeds) to evaluate under"
        required: true
        default: quick
        type: choice
        options: [quick, standard, paper]
permissions:
  contents: write
  pull-requests: write
concurrency:
  group: hidden-seeds-${{ inputs.submission }}
  cancel-in-progress: false
jobs:
  evaluate:
    runs-on: ubuntu-latest
    container:
      image: python:3.11-bookworm
      options: --privileged
    timeout-minutes: 360
    environment: hidden-seeds
    steps:
      - uses: actions/checkout@v6
      - run: bash scripts/setup.sh
      - name: Evaluate on the hidden seeds
        env:
          OTA_HIDDEN_SEED_SALT: ${{ secrets.OTA_HIDDEN_SEED_SALT }}
          SUBMISSION: ${{ inputs.submission }}
          PROFILE: ${{ inputs.profile }}
        run: bash scripts/evaluate_hidden.sh "$SUBMISSION" "$PROFILE"
      - name: Open a pull request with the rows
        env:
          GH_TOKEN: ${{ github.token }}
          SUBMISSION: ${{ inputs.submission }}
          PROFILE: ${{ inputs.profile }}
        run: bash scripts/open_results_pr.sh "$SUBMISSION" "$PROFILE"
