#!/usr/bin/env bash
# `make reproduce-fetchpush`: the FetchPush study (REPRODUCTION.md, "FetchPush").
# Two scripted demo sets of gym:FetchPush-v4 (optimal; coverage-sub-optimal, the easiest 30%
# of initial-goal distances) side by side, then one sweep of HER, DDPGfD+HER, Goal-GAIL and
# Goal-SGAIL on the coverage demos over seeds 0-4, two runs at a time, then the stage tables
# against HER (Table 4.1) and of Goal-SGAIL against Goal-GAIL (Table 4.2). Runs resume: run it
# again after an interruption and only the unfinished runs continue.
#
# SWEEP and RES point it elsewhere (the reduced CI version in tests/fetchpush_study.rs):
# the sweep file's [demos] coverage must be "$RES/demos/coverage".
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${DEXLFD_BIN:-target/release/dexlfd}
PARALLEL=${PARALLEL:-2}
SWEEP=${SWEEP:-experiments/fetchpush/sweep.toml}
RES=${RES:-results/fetchpush}
EPISODES=${DEMO_EPISODES:-50}
TASK=gym:FetchPush-v4
start=$(date +%s)

mkdir -p "$RES/demos"
for q in optimal coverage; do
  if [ ! -f "$RES/demos/$q/dataset.json" ]; then
    rm -rf "$RES/demos/$q"
    "$BIN" expert --task "$TASK" --quality "$q" --episodes "$EPISODES" --seed 1000000 \
      --out "$RES/demos/$q"
  fi
done
"$BIN" demos compare "$RES/demos/optimal" "$RES/demos/coverage" \
  --png "$RES/demos_compare.png" | tee "$RES/demos_compare.txt"

"$BIN" sweep --config "$SWEEP" --parallel "$PARALLEL" | tee "$RES/stages-vs-her.md"

# Goal-SGAIL against Goal-GAIL on the same demos (thesis Table 4.2).
out=$(sed -n 's/^out *= *"\(.*\)"/\1/p' "$SWEEP")
runs="$(dirname "$SWEEP")/$out/gym_FetchPush-v4"
stage=$(sed -n 's/^stage_epochs *= *//p' "$SWEEP")
"$BIN" compare "$runs" --baseline goal-gail --stage-epochs "${stage:-7}" \
  --out "$runs/compare-vs-goal-gail" > "$RES/stages-vs-goal-gail.md"
echo "FetchPush study: done in $(( ($(date +%s) - start) / 60 )) min; tables under $RES"
