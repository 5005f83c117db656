#!/usr/bin/env bash
# Train a highway policy through the traffic curriculum of docs/training.md ("Speed from an empty road"):
# lcmsp/HighwayStyle-v2, the PopArt value normalisation and scripts/train_highway.sh's recipe otherwise,
# first on an empty road, then among more and more vehicles, ending in the env's own 50 (the paper's).
# Each stage resumes the run where the last one stopped, so an interrupted curriculum continues with the
# same command (a finished stage returns at once).
# Usage: RUN_DIR=runs/highway-v2 [WORKERS=1 ENVS=4 SEED=0] ./scripts/train_highway_curriculum.sh [last-update]
set -euo pipefail
cd "$(dirname "$0")/.."
export RUN_DIR="${RUN_DIR:-runs/highway-v2}" ENV_VERSION=2 VALUE_NORM=true WORKERS="${WORKERS:-1}" ENVS="${ENVS:-4}"
LAST="${1:-1000}"
# traffic:last update of the stage. Small steps: a jump from 1 to 3 vehicles lost Speed (docs/training.md).
STAGES=(empty:50 1:100 2:200 3:230 4:260 5:290 6:320 8:360 10:420 15:480 20:560 30:640 40:720 "0:$LAST")
for stage in "${STAGES[@]}"; do
  traffic="${stage%%:*}" updates="${stage##*:}"
  resume=() done_updates=0
  if [ -f "$RUN_DIR/checkpoint.pt" ]; then
    resume=(--resume)
    done_updates=$(.venv/bin/python -c "import sys; from marl.checkpoint import load_file; print(load_file(sys.argv[1])['update'])" \
                   "$RUN_DIR/checkpoint.pt")
  fi
  if [ "$done_updates" -ge "$updates" ]; then continue; fi
  echo "stage: traffic $traffic to update $updates (from $done_updates)"
  TRAFFIC="$traffic" UPDATES="$updates" ./scripts/train_highway.sh "${resume[@]}"
done
