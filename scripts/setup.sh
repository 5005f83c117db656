#!/usr/bin/env bash
# One-time, idempotent set-up of a fresh Debian machine as root: the GRF engine's
# build dependencies, a virtual environment in .venv, gfootball 2.10.2 built from
# source, and this project with the extras named in $LCMSP_EXTRAS. chromium and
# chromium-driver are the browser the coach console's tests drive (tests/test_console.py).
set -euo pipefail
cd "$(dirname "$0")/.."

EXTRAS="${LCMSP_EXTRAS:-football,highway,talar,llm,rl,plots,ray,console,dev}"
APT_PACKAGES=(git cmake build-essential libgl1-mesa-dev libsdl2-dev libsdl2-image-dev
  libsdl2-ttf-dev libsdl2-gfx-dev libboost-all-dev libdirectfb-dev mesa-utils xvfb
  chromium chromium-driver)

missing=()
for pkg in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "[setup] installing Debian packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

if [ ! -x .venv/bin/python ]; then
  echo "[setup] creating .venv"
  python3.11 -m venv .venv 2>/dev/null || python3 -m venv .venv
fi
PY=.venv/bin/python
"$PY" -m pip install -q --upgrade pip wheel setuptools

# torch is pinned: the CPU build lies on local disk, an unpinned torch pulls CUDA.
"$PY" -m pip install -q "torch==2.13.0"

if ! "$PY" -c "import gfootball" 2>/dev/null; then
  echo "[setup] building gfootball 2.10.2 from source (about 6 minutes the first time)"
  # gfootball's build script imports psutil with whatever `python3` is first on
  # PATH, so its build can be neither isolated nor run outside the venv.
  export PATH="$PWD/.venv/bin:$PATH"
  "$PY" -m pip install -q psutil six absl-py "gym==0.26.2" pygame opencv-python-headless scipy "numpy>=1.26"
  "$PY" -m pip install -q --no-build-isolation "gfootball==2.10.2"
fi

echo "[setup] installing lcmsp-football[$EXTRAS]"
"$PY" -m pip install -q -e ".[$EXTRAS]"

if [[ ",$EXTRAS," == *",ray,"* ]]; then
  # Without its torchvision requirement (see the ray extra in pyproject.toml); the rest came with the extra.
  "$PY" -m pip install -q --no-deps "benchmarl==1.5.2"
fi
echo "[setup] done: $("$PY" -c 'import sys; print(sys.executable)')"
