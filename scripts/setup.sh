#!/usr/bin/env bash
# Installs ota-skill and what it needs on a Debian 12/13 machine (run as root, or with sudo).
#   system: Vulkan loader + Mesa lavapipe >= 24.3 (software rendering) where no NVIDIA driver is present,
#           bubblewrap (the sandbox of submitted policies)
#   browser: Debian's chromium, for the site's browser tests
#   python: torch (CPU build 2.13.0 where there is no CUDA), then this package with its test and ray extras
# Usage: bash scripts/setup.sh            (into the active Python / virtualenv)
set -euo pipefail
cd "$(dirname "$0")/.."

PY=${PYTHON:-python3}
SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"

have_nvidia() { command -v nvidia-smi >/dev/null 2>&1 && nvidia-smi -L >/dev/null 2>&1; }

mesa_version() {
  dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null | sed -E 's/^[0-9]+://; s/[^0-9.].*$//'
}

mesa_ok() {  # lavapipe needs Mesa >= 24.3
  local v; v=$(mesa_version); [ -n "$v" ] || return 1
  dpkg --compare-versions "$v" ge 24.3
}

install_system() {
  if ! command -v apt-get >/dev/null 2>&1; then
    echo "setup: no apt-get; install libvulkan1 and Mesa >= 24.3 (lavapipe) yourself" >&2; return
  fi
  local debian; debian=$(cut -d. -f1 /etc/debian_version 2>/dev/null || echo 0)
  local pkgs="libvulkan1 vulkan-tools bubblewrap"
  if have_nvidia; then
    echo "setup: NVIDIA driver found; using its Vulkan driver"
    dpkg -s $pkgs >/dev/null 2>&1 || { $SUDO apt-get update -q; $SUDO apt-get install -y -q $pkgs; }
    return
  fi
  if dpkg -s $pkgs >/dev/null 2>&1 && mesa_ok; then
    echo "setup: $pkgs and Mesa $(mesa_version) already installed"; return
  fi
  if [ "$debian" = "12" ]; then
    echo "deb http://deb.debian.org/debian bookworm-backports main" | $SUDO tee /etc/apt/sources.list.d/bookworm-backports.list >/dev/null
    $SUDO apt-get update -q
    $SUDO apt-get install -y -q $pkgs
    $SUDO apt-get install -y -q -t bookworm-backports mesa-vulkan-drivers
  else
    $SUDO apt-get update -q
    $SUDO apt-get install -y -q $pkgs mesa-vulkan-drivers
  fi
  mesa_ok || { echo "setup: Mesa $(mesa_version) < 24.3: CPU rendering will not work" >&2; exit 1; }
}

install_browser() {  # Debian's Chromium, which tests/test_site.py drives through Playwright
  command -v apt-get >/dev/null 2>&1 || { echo "setup: no apt-get; install Chromium yourself" >&2; return; }
  [ -x /usr/bin/chromium ] || { $SUDO apt-get update -q; $SUDO apt-get install -y -q chromium; }
}

install_python() {
  if have_nvidia; then
    $PY -m pip install -q torch
  else
    $PY -m pip install -q torch==2.13.0   # the CPU build
  fi
  $PY -m pip install -q -e ".[test,ray]"
}

install_system
install_browser
install_python
$PY -m pip check
echo "setup: done"
