#!/usr/bin/env bash
# Train (or, with --resume, continue) the v1 highway policy (checkpoints/highway-v1, shipped until 2026-12-20) on
# lcmsp/HighwayStyle-v1 (ENV_VERSION=2: lcmsp/HighwayStyle-v2, which also observes the gaps in the ego's and the neighbouring lanes).
# The run folder holds checkpoint.pt (to resume), policy.pt (to act), progress.jsonl and TensorBoard logs.
# The recipe (docs/training.md, "Highway v1"): gamma 0.99 (the v1 collision cost's horizon), entropy 0.03
# annealed to 0.01 over 300 updates, the per-term critic, half of the episodes on evaluation-like styles,
# batches of 4,096 transitions (a 2-core machine cannot afford the paper's 15,000 at a useful update rate),
# Adam beta1 0.9, 4 epochs, and each reward term's advantage standardised on its own before the sum
# (ADV_NORM=per_term; ADV_NORM=sum is the 2026-12-15 run's setting, under which no style acted).
# CRITIC=scalar trains the A/B run's scalar-critic arm instead. TRAFFIC=N trains among N other vehicles
# instead of the env's 50, TRAFFIC=empty with none at all (the traffic curriculum, docs/training.md; it may
# change on --resume; scripts/train_highway_curriculum.sh runs its stages). VALUE_NORM=true turns on the
# PopArt value normalisation (docs/training.md).
# The v0 policy was trained by the previous version of this script (docs/results.md). The shipped policy
# (checkpoints/highway, on v4) was fine-tuned from the driver's copy by scripts/train_highway_imitation.sh, which calls this one.
set -euo pipefail
cd "$(dirname "$0")/.."
RUN_DIR="${RUN_DIR:-checkpoints/highway-v1}"
PER_TERM=true
if [ "${TRAFFIC:-0}" = empty ]; then ROAD=(--styles.empty_road true); else ROAD=(--styles.traffic_vehicles "${TRAFFIC:-0}"); fi
if [ "${CRITIC:-per_term}" = "scalar" ]; then PER_TERM=false; fi
exec .venv/bin/lcmsp train --scenario highway --env_version "${ENV_VERSION:-1}" --run-dir "$RUN_DIR" --seed "${SEED:-0}" \
  --updates "${UPDATES:-400}" --checkpoint_every 10 \
  --rollout.num_workers "${WORKERS:-2}" --rollout.envs_per_worker "${ENVS:-2}" --rollout.batch_size 4096 \
  --ppo.learning_rate 3e-4 --ppo.adam_beta1 0.9 --ppo.epochs 4 --ppo.gamma 0.99 \
  --ppo.entropy_coef 0.03 --ppo.entropy_coef_final 0.01 --ppo.entropy_anneal_updates 300 \
  --critic.per_term "$PER_TERM" --critic.advantage_norm "${ADV_NORM:-per_term}" --critic.advantage_power "${ADV_POWER:-0.5}" \
  --styles.eval_share 0.5 \
  --network.value_norm "${VALUE_NORM:-false}" "${ROAD[@]}" "$@"
