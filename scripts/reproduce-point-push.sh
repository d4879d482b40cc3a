#!/usr/bin/env bash
# `make reproduce-point-push`: the point-push study (REPRODUCTION.md, "point-push").
# Three scripted demo sets, then two sweeps (RL-style demos; teleop-like demos) of HER,
# DDPGfD+HER, Goal-GAIL and Goal-SGAIL over seeds 0-4, two runs at a time, then the stage
# tables against HER and of Goal-SGAIL against Goal-GAIL. Runs resume: run it again after an
# interruption and only the unfinished runs continue.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${DEXLFD_BIN:-target/release/dexlfd}
PARALLEL=${PARALLEL:-2}
EXP=experiments/point-push
RES=results/point-push
TASK='{"grip": true, "threshold": 0.1, "horizon": 50, "goal_range": 0.6}'
start=$(date +%s)

mkdir -p "$RES/demos"
for q in optimal coverage teleop; do
  if [ ! -f "$RES/demos/$q/dataset.json" ]; then
    rm -rf "$RES/demos/$q"
    "$BIN" expert --task-config "$TASK" --quality "$q" --episodes 50 --seed 1000000 \
      --out "$RES/demos/$q"
  fi
done
"$BIN" demos compare "$RES/demos/optimal" "$RES/demos/coverage" "$RES/demos/teleop" \
  --png "$RES/demos_compare.png" | tee "$RES/demos_compare.txt"

"$BIN" sweep --config "$EXP/rl-demos.toml" --parallel "$PARALLEL"
"$BIN" sweep --config "$EXP/teleop-demos.toml" --parallel "$PARALLEL"

# Goal-SGAIL against Goal-GAIL on the same demos (thesis Tables 4.2 and 4.3, right).
for set in optimal coverage; do
  "$BIN" compare "$RES/rl-demos/point-push" --baseline "goal-gail-$set" --stage-epochs 12 \
    --out "$RES/rl-demos/point-push/compare-vs-goal-gail-$set" > /dev/null
done
"$BIN" compare "$RES/teleop-demos/point-push" --baseline goal-gail --stage-epochs 12 \
  --out "$RES/teleop-demos/point-push/compare-vs-goal-gail" > /dev/null
echo "point-push study: done in $(( ($(date +%s) - start) / 60 )) min; tables under $RES"
