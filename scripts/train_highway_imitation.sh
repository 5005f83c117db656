#!/usr/bin/env bash
# Highway by imitation, then PPO (docs/training.md, "Highway: imitation, then PPO"): copy the scripted style
# driver (envs/highway/driver.py) into the policy network by DAgger (lcmsp imitate, into IMITATE_DIR), then
# train that network on the lcmsp/HighwayStyle-v2 style rewards (lcmsp train --init_from, into RUN_DIR).
# Run it again to continue: the imitation is skipped once IMITATE_DIR holds its policy, and the training
# resumes from RUN_DIR's checkpoint. The fine-tune keeps the copy's driving close at first: learning rate 1e-4,
# entropy 0.01 from the start (no anneal from 0.03, which would scatter the copied choices), advantages
# summed (ADV_NORM=sum), PopArt value normalisation (the critic learnt the returns' scale in the imitation).
# TEACHER=w keeps the driver in the loss during the fine-tune (kickstarting, docs/training.md): the cross-entropy
# on the driver's action at every state the policy visits, weighted w at first and TEACHER_FINAL (default w / 5)
# after TEACHER_UPDATES updates (default 100), each driver action weighted by its share of the labels to the power
# -TEACHER_BALANCE (default 0, the plain cross-entropy; 0.5, which counts its rare brakes and escapes more, crashed more
# on 2026-12-20); TEACHER=0 (the default) fine-tunes on the rewards alone. ENV_VERSION=3 fine-tunes behind the safety
# shield (docs/highway.md); the kickstarted v3 run: ENV_VERSION=3 TEACHER=0.5. ENV_VERSION=4: v3 with a TTC term that
# also pays for a short headway (IMITATE_DIR may name a v3 run to start from: same observation). ENV_VERSION=5: v4
# whose shield also steers out of the lane of a car slower than the ego can drive (a v4 run starts it).
# Usage: [RUN_DIR=runs/highway-imitate-ppo] [IMITATE_DIR=runs/highway-imitate] [UPDATES=N] [THREADS=1] [TEACHER=w]
#        ./scripts/train_highway_imitation.sh [overrides for lcmsp train]
set -euo pipefail
cd "$(dirname "$0")/.."
RUN_DIR="${RUN_DIR:-runs/highway-imitate-ppo}"
IMITATE_DIR="${IMITATE_DIR:-runs/highway-imitate}"
SEED="${SEED:-0}"
VERSION="${ENV_VERSION:-2}"  # 3, 4: behind the safety shield (docs/highway.md); the copy of v2 starts them alike
if [ ! -f "$IMITATE_DIR/policy.pt" ]; then
  .venv/bin/lcmsp imitate --scenario highway --env_version "$VERSION" --network.value_norm true --critic.per_term true \
    --styles.eval_share 0.5 --ppo.gamma 0.99 --seed "$SEED" --torch_threads "${THREADS:-1}" \
    --run-dir "$IMITATE_DIR" --rounds "${ROUNDS:-6}" --episodes "${EPISODES:-40}"
fi
TEACHER="${TEACHER:-0}"
TEACHER_FINAL="${TEACHER_FINAL:-$(python3 -c "print($TEACHER / 5)")}"
KICKSTART=(--ppo.teacher_coef "$TEACHER" --ppo.teacher_coef_final "$TEACHER_FINAL"
           --ppo.teacher_anneal_updates "${TEACHER_UPDATES:-100}" --ppo.teacher_balance "${TEACHER_BALANCE:-0}")
if [ "$TEACHER" = 0 ]; then KICKSTART=(); fi
if [ -f "$RUN_DIR/checkpoint.pt" ]; then START=(--resume); else START=(--init_from "$IMITATE_DIR"); fi
RUN_DIR="$RUN_DIR" ENV_VERSION="$VERSION" VALUE_NORM=true WORKERS="${WORKERS:-1}" ENVS="${ENVS:-4}" UPDATES="${UPDATES:-1000}" \
  ADV_NORM="${ADV_NORM:-sum}" SEED="$SEED" exec ./scripts/train_highway.sh "${START[@]}" \
  --torch_threads "${THREADS:-1}" --ppo.entropy_coef 0.01 --ppo.entropy_anneal_updates 0 --ppo.learning_rate 1e-4 "${KICKSTART[@]}" "$@"
