#!/usr/bin/env bash
# Train (or, with --resume, continue) the shipped highway multi-style policy.
# The run folder holds checkpoint.pt (to resume), policy.pt (to act), progress.jsonl and TensorBoard logs.
# Settings that differ from Table 6: Adam beta1 0.9, 4 epochs, gamma 0.95, entropy 0.01, batch 4,096
# (a 2-core machine cannot afford the paper's 15,000-transition batches at a useful update rate).
set -euo pipefail
cd "$(dirname "$0")/.."
RUN_DIR="${RUN_DIR:-checkpoints/highway}"
exec .venv/bin/lcmsp train --scenario highway --run-dir "$RUN_DIR" --seed 0 --updates "${UPDATES:-250}" \
  --checkpoint_every 10 --rollout.num_workers 2 --rollout.envs_per_worker 2 --rollout.batch_size 4096 \
  --ppo.learning_rate 3e-4 --ppo.adam_beta1 0.9 --ppo.epochs 4 --ppo.gamma 0.95 --ppo.entropy_coef 0.01 "$@"
