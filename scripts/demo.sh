#!/usr/bin/env bash
# Set everything up (idempotent) and run the main job: a short 5v5 match between
# two teams under different random styles, printing each team's in-game metrics.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
export SDL_VIDEODRIVER=offscreen HF_HUB_OFFLINE=1 TRANSFORMERS_OFFLINE=1
exec .venv/bin/lcmsp match "$@"
