#!/usr/bin/env bash
# Re-measure the shipped policies as docs/results.md reports them; each study writes a report
# folder under reports/shipped/ (tables as CSV/JSON, plots, summary.md, raw results).
# Usage: ./scripts/evaluate_shipped.sh [highway|grf-single-player|grf-two-player|grf-5v5 ...] (default: all)
# POLICY_SUFFIX=-v0 evaluates checkpoints/<scenario>-v0 (the first shipped policies) instead.
set -euo pipefail
cd "$(dirname "$0")/.."
export SDL_VIDEODRIVER=offscreen HF_HUB_OFFLINE=1 TRANSFORMERS_OFFLINE=1
OUT="${OUT:-reports/shipped}"
WORKERS="${WORKERS:-2}"
evaluate() { .venv/bin/lcmsp evaluate "$@" --workers "$WORKERS" --no-progress --overwrite; }

[ $# -gt 0 ] || set -- highway grf-single-player grf-two-player grf-5v5
for s in "$@"; do
  policy="checkpoints/$s${POLICY_SUFFIX:-}"
  if [ "$s" = grf-5v5 ]; then  # a third of a match per episode: 13 parameters x 29 settings
    evaluate controllability --scenario "$s" --policy "$policy" --episodes 2 --seeds 0 --max-steps 1000 \
      --out "$OUT/$s-controllability"
  else
    evaluate controllability --scenario "$s" --policy "$policy" --episodes 4 --seeds 0,1 --out "$OUT/$s-controllability"
  fi
  case "$s" in
    highway|grf-single-player|grf-two-player)
      if [ "$s" = highway ]; then
        evaluate indicators --scenario "$s" --policy "$policy" --episodes 6 --seeds 0,1 --out "$OUT/$s-indicators"
      fi
      evaluate combinations --scenario "$s" --policy "$policy" --episodes 3 --seeds 0,1 --out "$OUT/$s-combinations"
      if [ "$s" != highway ]; then  # chance level, for comparison
        evaluate combinations --scenario "$s" --policy random --episodes 3 --seeds 0,1 --out "$OUT/$s-combinations-random"
      fi
      evaluate alignment --translator talar --held-out --scenario "$s" --out "$OUT/$s-alignment-talar"
      evaluate execution --translator talar --held-out --scenario "$s" --policy "$policy" --episodes 2 --seeds 0,1 \
        --out "$OUT/$s-execution-talar"
      ;;
    grf-5v5)  # issue 17's match record: 20 matches at the baseline style, then Table 12
      evaluate extremes --scenario "$s" --policy "$policy" --params baseline --episodes 20 --seeds 0 \
        --opponent-difficulty 0.05 --out "$OUT/$s-baseline-0.05"
      for difficulty in 0.05 1.0; do
        evaluate extremes --scenario "$s" --policy "$policy" --episodes 1 --seeds 0 \
          --opponent-difficulty "$difficulty" --out "$OUT/$s-extremes-$difficulty"
      done
      ;;
    *) echo "unknown scenario $s" >&2; exit 2 ;;
  esac
done
