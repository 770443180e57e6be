#!/usr/bin/env bash
# CI: the package as a user gets it. Builds the wheel, installs it (not editable) into a fresh venv
# that reuses the installed dependencies, and from outside the checkout: runs the README's environment snippet with
# no extras (Ray made unimportable), checks that every console script answers --help, and trains the smoke profile.
#   fails if the wheel lacks anything read at run time (method JSONs, the paper's numbers), imports code from the
#   checkout, needs an extra for the snippet, or asks for Ray outside the [ray] extra
# Usage: bash scripts/check_wheel.sh       (after scripts/setup.sh; about a minute on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."

PY=${PYTHON:-python3}
WORK=$(mktemp -d "${TMPDIR:-/tmp}/ota_wheel.XXXXXX")
trap 'rm -rf "$WORK"' EXIT

# build from a copy of what the wheel is made of, so no build/ or *.egg-info lands in the checkout
mkdir -p "$WORK/src"
cp pyproject.toml README.md "$WORK/src/"
cp -r ota_skill "$WORK/src/"
find "$WORK/src" -name __pycache__ -prune -exec rm -rf {} +
$PY -m pip wheel -q --no-deps --no-build-isolation -w "$WORK/dist" "$WORK/src"

# --without-pip: no ensurepip needed (Debian's python3 lacks it without python3-venv); this pip installs
$PY -m venv --system-site-packages --without-pip "$WORK/venv"
$PY -m pip --python "$WORK/venv/bin/python" install -q --no-deps "$WORK"/dist/ota_skill-*.whl

# the README's environment snippet: the python block between its markers
sed -n '/<!-- snippet: env/,/<!-- end snippet -->/p' README.md | sed '1,2d;$d' | sed '$d' > "$WORK/snippet.py"
test -s "$WORK/snippet.py" || { echo "check_wheel: no environment snippet in README.md" >&2; exit 1; }

cd "$WORK"   # nothing of the checkout on sys.path
"$WORK/venv/bin/python" - "$WORK/venv" <<'EOF'
import sys
from pathlib import Path

import ota_skill
from ota_skill.agents.methods import BASELINES_DIR

venv = Path(sys.argv[1]).resolve()
assert venv in Path(ota_skill.__file__).resolve().parents, f"ota_skill imported from {ota_skill.__file__}, not the wheel"
assert (BASELINES_DIR / "ours.json").is_file(), f"the wheel holds no method configs under {BASELINES_DIR}"
from ota_skill.leaderboard import PAPER  # reads paper_results.csv from the package
assert PAPER["sr"]["ours"]["avg"] == (0.76, 0.15), "the wheel's paper_results.csv is not the paper's"
print(f"check_wheel: ota_skill {ota_skill.__version__} from {Path(ota_skill.__file__).parent}")
EOF
# without extras: `import ray` fails as where Ray is not installed, and the wheel asks for Ray only under [ray]
"$WORK/venv/bin/python" - "$WORK/snippet.py" <<'EOF'
import importlib.abc, importlib.metadata, runpy, sys

class NoExtras(importlib.abc.MetaPathFinder):
    """Ray, the [ray] extra, is not installed as far as this run knows."""
    def find_spec(self, name, path=None, target=None):
        if name == "ray" or name.startswith("ray."):
            raise ModuleNotFoundError(f"No module named {name!r} (check_wheel: installed without extras)")

asks = [r for r in importlib.metadata.requires("ota-skill") if r.split(";")[0].split("[")[0].strip().lower() == "ray"]
assert asks and all('extra == "ray"' in r for r in asks), f"the wheel asks for Ray outside the [ray] extra: {asks}"
sys.meta_path.insert(0, NoExtras())
runpy.run_path(sys.argv[1], run_name="__main__")
assert "ray" not in sys.modules
print("check_wheel: the README's environment snippet ran from the wheel without extras")
EOF
for script in ota-demos ota-train ota-evaluate ota-bench ota-leaderboard ota-submissions ota-vor ota-gpu-check; do
  "$WORK/venv/bin/$script" --help >/dev/null || { echo "check_wheel: $script --help failed" >&2; exit 1; }
done
echo "check_wheel: every console script answers --help"
start=$(date +%s)
OTA_DEMO_DIR="$WORK/demos" "$WORK/venv/bin/python" -m ota_skill.train --task press_switch --method ours \
  --profile smoke --run-dir "$WORK/run" --demo-dir "$WORK/demos"
test -f "$WORK/run/checkpoint.safetensors"
echo "check_wheel: smoke training from the wheel took $(( $(date +%s) - start )) s"
