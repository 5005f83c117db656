#!/usr/bin/env bash
# Train (or, with --resume, continue) a shipped football multi-style policy.
# Usage: SCENARIO=grf-single-player|grf-two-player|grf-5v5 [UPDATES=N] [WORKERS=W] [ENVS=E] ./scripts/train_football.sh [--resume] [overrides]
# The run folder (checkpoints/<scenario>) holds checkpoint.pt (to resume), policy.pt (to act),
# progress.jsonl and TensorBoard logs. Settings that differ from Table 6, chosen for a 2-core machine:
# Adam beta1 0.9, 4 epochs, gamma 0.99, learning rate 3e-4, entropy 0.01, batch 4,096 agent transitions.
# 5v5 trains in self-play against a snapshot pool and the built-in AI (TrainConfig.selfplay).
set -euo pipefail
cd "$(dirname "$0")/.."
SCENARIO="${SCENARIO:?set SCENARIO to grf-single-player, grf-two-player or grf-5v5}"
RUN_DIR="${RUN_DIR:-checkpoints/$SCENARIO}"
exec .venv/bin/lcmsp train --scenario "$SCENARIO" --run-dir "$RUN_DIR" --seed "${SEED:-0}" --updates "${UPDATES:-400}" \
  --checkpoint_every 5 --rollout.num_workers "${WORKERS:-2}" --rollout.envs_per_worker "${ENVS:-2}" \
  --rollout.batch_size "${BATCH:-4096}" --ppo.learning_rate 3e-4 --ppo.adam_beta1 0.9 --ppo.epochs 4 \
  --ppo.gamma 0.99 --ppo.entropy_coef 0.01 "$@"
