#!/usr/bin/env bash
# `make reproduce-teleop`: the teleop study (REPRODUCTION.md, "teleop"; thesis section 4.3).
# 1. Teleoperated demos of shadow-block-rotate-z (99-step episodes) recorded with
#    `dexlfd record --hindsight-goals` from hand video: the synthetic hand video (VIDEO_SECS
#    seconds) and, when ../shared/data is there, the real hand video at two hand scales; what
#    each source gave (and why the rest failed) goes to $RES/recording.txt. The teleop set is
#    every successful episode of them, merged.
# 2. RL demos: HER trained alone (RL_DEMO_EPOCHS epochs, seed 100; the thesis's "fully
#    trained RL agent"), then
#    RL_DEMO_EPISODES successful rollouts of its policy (`dexlfd rollout`); with
#    RL_DEMO_EPISODES=0 this is skipped and the study runs on the teleop demos alone.
# 3. The two sets side by side (thesis Fig. 4.6: goal-distance histograms, mean returns).
# 4. One sweep of HER, DDPGfD+HER, Goal-GAIL and Goal-SGAIL on both sets, seeds 0-2, two runs
#    at a time, then the stage tables against HER and of Goal-SGAIL against Goal-GAIL
#    (thesis Table 4.3). Everything resumes: finished stages and runs are skipped.
#
# STOP_AFTER=demos stops after step 3 (the demo sets, without training the four methods).
# SWEEP, RES, TASK_CONFIG and the variables above point it elsewhere (the reduced CI version in
# tests/teleop_study.rs); the sweep file's [demos] must be "$RES/demos/teleop" (and rl).
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${DEXLFD_BIN:-target/release/dexlfd}
PARALLEL=${PARALLEL:-2}
RES=${RES:-results/teleop}
VIDEO_SECS=${VIDEO_SECS:-280}
REAL_VIDEO=${REAL_VIDEO:-../shared/data/human_hand_video.mp4}
RL_DEMO_EPOCHS=${RL_DEMO_EPOCHS:-20}
RL_DEMO_EPISODES=${RL_DEMO_EPISODES:-50}
TRAIN=${TRAIN_CONFIG:-experiments/teleop/train.toml}
TASK=shadow-block-rotate-z
# The variant of the sweep files' [task_config] (REPRODUCTION.md, "teleop"); recording only
# uses its physics (the goals of a --hindsight-goals recording are the block's final pose).
TASK_CONFIG=${TASK_CONFIG:-'{"horizon": 99, "position_gain": 0.02, "relative_target_max_rad": 0.785}'}
if [ -z "${SWEEP:-}" ]; then
  if [ "$RL_DEMO_EPISODES" = 0 ]; then SWEEP=experiments/teleop/sweep-teleop-only.toml
  else SWEEP=experiments/teleop/sweep.toml; fi
fi
start=$(date +%s)
mkdir -p "$RES/demos" "$RES/video"

# 1. Teleoperated demos from hand video.
record() { # name, then the source arguments
  local name=$1; shift
  if [ ! -f "$RES/demos/video-$name/dataset.json" ]; then
    rm -rf "$RES/demos/video-$name"
    "$BIN" record "$@" --task "$TASK" --task-config "$TASK_CONFIG" --hindsight-goals \
      --out "$RES/demos/video-$name" | tee "$RES/recording-$name.txt"
  fi
}
if [ ! -f "$RES/video/synthetic.mp4" ]; then
  "$BIN" hand-video --out "$RES/video/synthetic.mp4" --seconds "$VIDEO_SECS"
fi
record synthetic --video "$RES/video/synthetic.mp4"
sets=("$RES/demos/video-synthetic")
if [ -f "$REAL_VIDEO" ]; then
  for scale in 1.0 1.2; do
    record "real-scale$scale" --video "$REAL_VIDEO" --scale "$scale"
    sets+=("$RES/demos/video-real-scale$scale")
  done
else
  echo "no real hand video at $REAL_VIDEO: the teleop set comes from the synthetic video alone"
fi
cat "$RES"/recording-*.txt > "$RES/recording.txt"
if [ ! -f "$RES/demos/teleop/dataset.json" ]; then
  rm -rf "$RES/demos/teleop"
  "$BIN" dataset merge --out "$RES/demos/teleop" "${sets[@]}"
fi

# 2. RL demos: a HER policy, rolled out.
compare_sets=("$RES/demos/teleop")
if [ "$RL_DEMO_EPISODES" != 0 ]; then
  if [ ! -f "$RES/demos/rl/dataset.json" ] || \
     [ "$("$BIN" dataset info "$RES/demos/rl" --json | sed -n 's/.*"episodes": *\([0-9]*\).*/\1/p')" -lt "$RL_DEMO_EPISODES" ]; then
    "$BIN" train --task "$TASK" --task-config "$TASK_CONFIG" --method her \
      --config "$TRAIN" --seed 100 --epochs "$RL_DEMO_EPOCHS" \
      --out "$RES/rl-demo-policy" $( [ -f "$RES/rl-demo-policy/metrics.csv" ] && echo --resume ) \
      > "$RES/rl-demo-policy.log" 2>&1
    "$BIN" rollout --policy "$RES/rl-demo-policy" --episodes "$RL_DEMO_EPISODES" \
      --max-attempts $((20 * RL_DEMO_EPISODES)) --out "$RES/demos/rl" || {
      echo "the RL demo policy did not give $RL_DEMO_EPISODES successful episodes (kept what it gave);"
      echo "train it longer (RL_DEMO_EPOCHS) or run the study on the teleop demos alone (RL_DEMO_EPISODES=0)"
      exit 1
    }
  fi
  compare_sets+=("$RES/demos/rl")
fi

# 3. The demo sets side by side (thesis Fig. 4.6).
"$BIN" demos compare "${compare_sets[@]}" --png "$RES/demos_compare.png" | tee "$RES/demos_compare.txt"
if [ "${STOP_AFTER:-}" = demos ]; then
  echo "teleop study: demo sets done in $(( ($(date +%s) - start) / 60 )) min (STOP_AFTER=demos)"
  exit 0
fi

# 4. The four methods, then the stage tables.
"$BIN" sweep --config "$SWEEP" --parallel "$PARALLEL" | tee "$RES/stages-vs-her.md"
out=$(sed -n 's/^out *= *"\(.*\)"/\1/p' "$SWEEP")
runs="$(dirname "$SWEEP")/$out/$TASK"
stage=$(sed -n 's/^stage_epochs *= *//p' "$SWEEP")
: > "$RES/stages-vs-goal-gail.md"
for base in $(ls "$runs" | sed -n 's/^\(goal-gail[a-z-]*\)-s[0-9]*$/\1/p' | sort -u); do
  "$BIN" compare "$runs" --baseline "$base" --stage-epochs "${stage:-5}" \
    --out "$runs/compare-vs-$base" >> "$RES/stages-vs-goal-gail.md"
done
echo "teleop study: done in $(( ($(date +%s) - start) / 60 )) min; tables under $RES"
