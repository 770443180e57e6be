#!/usr/bin/env bash
# The GPU check on a CUDA machine that holds this checkout and nothing installed (a lent device, no registry):
#   1. install: unpack _device/carry*/ (built here by scripts/prepare_gpu_carry.py) into _device/site (Python) and,
#      for each carried library the machine's ldconfig lacks, _device/sys (LD_LIBRARY_PATH; / is not touched);
#   2. python -m ota_skill.gpu_check: probe, pytest -m gpu, env throughput, a paper-profile training run.
# Report: $OUT/gpu_check.json (else _device/out/), with the install step's own record in it.
# Usage: bash scripts/gpu_check.sh [--install-only] [ota_skill.gpu_check arguments, e.g. --budget-s 480]
set -euo pipefail
cd "$(dirname "$0")/.."
REPO=$PWD
SITE=$REPO/_device/site
SYS=$REPO/_device/sys
OUT_DIR=${OUT:-$REPO/_device/out}
mkdir -p "$SITE" "$SYS" "$OUT_DIR"
start=$(date +%s.%N)

# -- system libraries: only those the machine lacks --------------------------------------------------
unpacked=()
for sonames in _device/carry*/gl/SONAMES; do
  [ -e "$sonames" ] || continue
  while read -r deb so; do
    if ldconfig -p | grep -q "^[[:space:]]*$so "; then continue; fi
    dpkg -x "$(dirname "$sonames")/$deb" "$SYS"
    unpacked+=("${deb%%_*}")
  done < "$sonames"
done
export LD_LIBRARY_PATH="$SYS/usr/lib/x86_64-linux-gnu:$SYS/lib/x86_64-linux-gnu${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"

# -- Python packages: each tarball once per machine ----------------------------------------------------
tarballs=()
for tarball in _device/carry*/*.tar.xz; do
  [ -e "$tarball" ] || continue
  mark="$SITE/.$(basename "$tarball").done"
  [ -f "$mark" ] || { tar -xJf "$tarball" -C "$SITE"; touch "$mark"; }
  tarballs+=("$(basename "$tarball")")
done
export PYTHONPATH="$SITE:$REPO${PYTHONPATH:+:$PYTHONPATH}"

# -- NVIDIA's Vulkan ICD where the loader would not look (device notes) ----------------------------------
icd=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
if [ -f "$icd" ] && [ ! -f /usr/share/vulkan/icd.d/nvidia_icd.json ] && [ -z "${VK_ICD_FILENAMES:-}${VK_DRIVER_FILES:-}" ]; then
  export VK_ICD_FILENAMES=$icd VK_DRIVER_FILES=$icd
  egl=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
  [ -f "$egl" ] && export __EGL_VENDOR_LIBRARY_FILENAMES=$egl
fi

python3 - "$OUT_DIR/install.json" "$start" "${tarballs[*]:-}" "${unpacked[*]:-}" <<'EOF'
import importlib.util, json, os, sys, time
from pathlib import Path
spec = importlib.util.spec_from_file_location("files", "ota_skill/utils/files.py")  # not the package: it needs gymnasium
files = importlib.util.module_from_spec(spec)
spec.loader.exec_module(files)
out, start, tarballs, debs = sys.argv[1], float(sys.argv[2]), sys.argv[3].split(), sys.argv[4].split()
site = Path(os.environ["PYTHONPATH"].split(os.pathsep)[0])
done = sorted(p.name[1:-5] for p in site.glob(".*.done"))
manifests = [json.loads(m.read_text()) for m in Path("_device").glob("carry*/MANIFEST.json")]
needed = {t for m in manifests for t in m["tarballs"]}
missing = sorted(needed - set(done)) if manifests else ["(no _device/carry*/MANIFEST.json)"]
if missing:
    print(f"gpu_check.sh: never installed here: {missing}; build _device/carry with scripts/prepare_gpu_carry.py "
          "and carry it (docs/scaling-out.md, 'An offline install')", file=sys.stderr)
record = {"status": "incomplete" if missing else "ok", "missing": missing,
          "seconds": round(time.time() - start, 1), "carried_tarballs": tarballs, "installed_tarballs": done,
          "debs_unpacked": debs, "site": str(site), "vk_icd": os.environ.get("VK_ICD_FILENAMES")}
files.atomic_write_text(out, json.dumps(record, indent=1) + "\n")
print(f"gpu_check.sh: install {record['status']} in {record['seconds']} s ({', '.join(done) or 'nothing'})")
EOF
if [ "${1:-}" = "--install-only" ]; then exit 0; fi
exec python3 -m ota_skill.gpu_check --out "$OUT_DIR/gpu_check.json" --install-report "$OUT_DIR/install.json" "$@"
