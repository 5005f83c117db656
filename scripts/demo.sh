#!/usr/bin/env bash
# Set everything up (idempotent) and run the main job: a few instructions are translated
# (TALAR offline; DTP when $LCMSP_LLM names an LLM), the shipped grf-single-player policy plays
# under each, and every episode is judged by the instruction's success criteria; replays and
# demo.json go to runs/demo. Arguments go to `lcmsp demo` (e.g. --scenario highway, or instructions).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
export SDL_VIDEODRIVER=offscreen HF_HUB_OFFLINE=1 TRANSFORMERS_OFFLINE=1
exec .venv/bin/lcmsp demo "$@"
