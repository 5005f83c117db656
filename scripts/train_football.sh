#!/usr/bin/env bash
# Train (or, with --resume, continue) a shipped football multi-style policy.
# Usage: SCENARIO=grf-single-player|grf-two-player|grf-5v5 [UPDATES=N] [WORKERS=W] [ENVS=E] ./scripts/train_football.sh [--resume] [overrides]
# The run folder (checkpoints/<scenario>) holds checkpoint.pt (to resume), policy.pt (to act),
# progress.jsonl and TensorBoard logs. Settings that differ from Table 6, chosen for a 2-core machine:
# Adam beta1 0.9, 4 epochs, learning rate 3e-4, batch 4,096 agent transitions.
# The small scenarios train on their v1 envs (docs/football.md; ENV_VERSION=2: the v2 envs, where a shot from
# the penalty area costs no style term and the first from the asked zone is paid, with ADV_NORM=power by
# default, docs/training.md; ENV_VERSION=3, single-player only: v2 with the approach to the asked zone shaped
# ten times as strongly, likewise with ADV_NORM=power) with gamma 0.995 (the v1 shaping
# terms' discount; the paper uses 0.999), entropy 0.02 (the paper's) annealed to 0.01 over 300
# updates, the per-term critic, half of the episodes on evaluation-like styles and, for the shot styles,
# half of their episodes starting in the attacking part of the pitch (ATTACK_START, a curriculum: lower it
# on --resume to anneal to the paper's starts; docs/training.md); in two-player, half of the pass-style episodes
# also start with the teammate a short pass away (PASS_START, likewise a curriculum; since 2026-12-21).
# Each reward term's advantage is standardised on its own before the sum (ADV_NORM=per_term, as for
# highway v1, docs/training.md); ADV_NORM=sum is the setting of the 2026-12-15/17 v1 runs: give it when
# resuming them (checkpoints/grf-single-player, the shipped single-player policy, and checkpoints/grf-two-player-v1), as a resume takes the
# normalisation this script passes (it names the change on stderr). ADV_NORM=power (ADV_POWER, default 0.5)
# lies between sum and per_term (docs/training.md, "Per-term critic").
# ENV_VERSION=0 gives the recipe of the v0 policies (gamma 0.99, entropy 0.01, scalar critic).
# The small v1 recipes run 8 envs per worker (ENVS=8: one forward pass acts for 8 envs, which measured
# 0.16 ms of acting per env step against 0.47 ms with 2). In the v1 recipes (5v5 included) the workers
# collect the next batch while the learner runs the PPO update (OVERLAP=true, --rollout.overlap: each batch
# is acted by the weights of the update before; docs/training.md, "Overlapped collection") with 1 torch
# thread (THREADS=1: with 2 it contends with the workers for the 2 cores); OVERLAP=false THREADS=2 is the
# recipe before 2026-12-21.
# Resume the 2026-12-15/17 v1 runs with ENVS=2 (docs/training.md).
# 5v5 v1 (the lead-change win term, docs/football.md) trains with gamma 0.999, the per-term critic with each
# term's advantage divided by the root of its spread (ADV_NORM=power; since 2026-12-21: under per_term, the
# setting of the 2026-12-18 run in checkpoints/grf-5v5-v1, which a resume of it must give, the team stopped
# shooting by update 150) and half of the episodes on evaluation-like styles, in self-play against a snapshot
# pool and the built-in AI (TrainConfig.selfplay). ENV_VERSION=0 gives the recipe of the shipped v0 policies.
set -euo pipefail
cd "$(dirname "$0")/.."
SCENARIO="${SCENARIO:?set SCENARIO to grf-single-player, grf-two-player or grf-5v5}"
VERSION="${ENV_VERSION:-1}"
if [ "$VERSION" = 0 ]; then DEFAULT_ENVS=2; DEFAULT_OVERLAP=false; DEFAULT_THREADS=2
elif [ "$SCENARIO" = grf-5v5 ]; then DEFAULT_ENVS=2; DEFAULT_OVERLAP=true; DEFAULT_THREADS=1
else DEFAULT_ENVS=8; DEFAULT_OVERLAP=true; DEFAULT_THREADS=1
fi
# The v0 policies are in checkpoints/<scenario>-v0 once a later one ships (every scenario since 2026-12-21),
# else in checkpoints/<scenario>; a v1 run trains in runs/<scenario>-v1 until it ships.
V0_DIR="checkpoints/$SCENARIO"; if [ -d "checkpoints/$SCENARIO-v0" ]; then V0_DIR="checkpoints/$SCENARIO-v0"; fi
if [ "$VERSION" = 0 ]; then RUN_DIR="${RUN_DIR:-$V0_DIR}"; else RUN_DIR="${RUN_DIR:-runs/$SCENARIO-v1}"; fi
if [ "$VERSION" = 0 ]; then
  RECIPE=(--ppo.gamma 0.99 --ppo.entropy_coef 0.01)
elif [ "$SCENARIO" = grf-5v5 ]; then
  # 3,000-step matches: gamma 0.999 (the paper's; a 1,000-step horizon) with the lead-change win term of v1.
  RECIPE=(--ppo.gamma 0.999 --ppo.entropy_coef 0.02 --ppo.entropy_coef_final 0.01 --ppo.entropy_anneal_updates 300
          --critic.per_term true --critic.advantage_norm "${ADV_NORM:-power}" --critic.advantage_power "${ADV_POWER:-0.5}"
          --styles.eval_share 0.5)
else
  # v2 pays a shot from the asked zone in its own scale: per-term standardisation discards it (the shots
  # die), the plain sum lets it drown the per-step styles; power 0.5 keeps some of both (docs/training.md).
  if [ "$VERSION" -ge 2 ]; then DEFAULT_ADV_NORM=power; else DEFAULT_ADV_NORM=per_term; fi
  RECIPE=(--ppo.gamma 0.995 --ppo.entropy_coef 0.02 --ppo.entropy_coef_final 0.01 --ppo.entropy_anneal_updates 300
          --critic.per_term true --critic.advantage_norm "${ADV_NORM:-$DEFAULT_ADV_NORM}" --critic.advantage_power "${ADV_POWER:-0.5}"
          --styles.eval_share 0.5
          --styles.attack_start_share "${ATTACK_START:-0.5}")
  # Two-player: half of the pass-style episodes start with the teammate a short pass away (PASS_START).
  if [ "$SCENARIO" = grf-two-player ]; then RECIPE+=(--styles.pass_start_share "${PASS_START:-0.5}"); fi
fi
exec .venv/bin/lcmsp train --scenario "$SCENARIO" --env_version "$VERSION" --run-dir "$RUN_DIR" --seed "${SEED:-0}" \
  --torch_threads "${THREADS:-$DEFAULT_THREADS}" --rollout.overlap "${OVERLAP:-$DEFAULT_OVERLAP}" \
  --updates "${UPDATES:-400}" --checkpoint_every 5 --rollout.num_workers "${WORKERS:-2}" \
  --rollout.envs_per_worker "${ENVS:-$DEFAULT_ENVS}" --rollout.batch_size "${BATCH:-4096}" --ppo.learning_rate 3e-4 \
  --ppo.adam_beta1 0.9 --ppo.epochs 4 "${RECIPE[@]}" "$@"
