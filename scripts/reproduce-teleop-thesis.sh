#!/usr/bin/env bash
# `make reproduce-teleop-thesis`: the teleop study on the thesis's own task (REPRODUCTION.md,
# "teleop on shadow-block-thesis"; thesis section 4.3, Table 4.3, Figs. 4.6-4.7).
# 1. The operator's skill: HER on shadow-block-thesis (seed 0, OPERATOR_EPOCHS epochs, the
#    earlier study's settings), its policy at the last epoch.
# 2. Demo sets, each named for what it is:
#    - operator: goal-directed episodes of that policy as the operator (`--source operator:`),
#      with its default imperfections (200 ms reaction, motor noise 0.05), the wrist passed
#      through (--wrist from-orientation), seen by the perfect camera (the pose's own
#      keypoints: MediaPipe loses the policy's poses, see step 6), success-filtered, out of
#      OPERATOR_EPISODES episodes;
#    - rl: the policy rolled out without noise (RL_DEMO_EPISODES successful episodes);
#    - hindsight: the real hand video with --hindsight-goals at hand scales 1.0 and 1.2 (when
#      ../shared/data is there).
# 3. The sets side by side (thesis Fig. 4.6), and what each recording gave.
# 4. The sweeps into one directory: HER, Goal-GAIL, Goal-SGAIL (5 seeds), DDPGfD+HER, the two
#    Goal-GAIL ablations and the rl set (3 seeds); then the stage tables against HER and
#    against Goal-GAIL.
# 5. The discriminator at both rates (40 batches a cycle, and one per episode) with the operator
#    and the hindsight demos: Goal-GAIL, seed 0, D_RATE_EPOCHS epochs each.
# 6. operator-mediapipe: the same operator filmed and tracked by MediaPipe,
#    OPERATOR_MP_EPISODES episodes with failures kept, for its success rate (not trained on).
# Everything resumes: finished recordings, runs and epochs are skipped.
#
# STOP_AFTER=demos stops after step 3. RES, SWEEPS (a directory of sweep files like
# experiments/teleop-thesis/), TASK_CONFIG (a --task-config for the recordings and the runs
# outside the sweeps; the sweep files carry their own) and the variables above point it
# elsewhere: `tests/teleop_study.rs` runs every stage at a size CI finishes in a minute or two.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${DEXLFD_BIN:-target/release/dexlfd}
PARALLEL=${PARALLEL:-2}
RES=${RES:-results/teleop/thesis}
SWEEPS=${SWEEPS:-experiments/teleop-thesis}
TASK=shadow-block-thesis
OPERATOR_EPOCHS=${OPERATOR_EPOCHS:-12}
OPERATOR_TRAIN=${OPERATOR_TRAIN:-experiments/teleop/train.toml}
OPERATOR_EPISODES=${OPERATOR_EPISODES:-1200}
OPERATOR_MP_EPISODES=${OPERATOR_MP_EPISODES:-100}
RL_DEMO_EPISODES=${RL_DEMO_EPISODES:-30}
D_RATE_EPOCHS=${D_RATE_EPOCHS:-3}
REAL_VIDEO=${REAL_VIDEO:-../shared/data/human_hand_video.mp4}
TASK_CONFIG=${TASK_CONFIG:-}
tc=()
[ -n "$TASK_CONFIG" ] && tc=(--task-config "$TASK_CONFIG")
start=$(date +%s)
mkdir -p "$RES/demos"
episodes_of() { "$BIN" dataset info "$1" --json | sed -n 's/.*"episodes": *\([0-9]*\).*/\1/p'; }

# 1. The operator's policy.
# Only needed to record a set: the committed demo sets are the study's input, and the policy
# (not committed) is trained again only when a set that it records is missing.
POLICY_RUN="$RES/operator-policy"
needs_policy=0
for set in operator rl operator-mediapipe; do
  [ -f "$RES/demos/$set/dataset.json" ] || needs_policy=1
done
if [ "$needs_policy" = 1 ] && [ ! -f "$POLICY_RUN/policy.json" ]; then
  "$BIN" train --task "$TASK" "${tc[@]}" --method her --config "$OPERATOR_TRAIN" --seed 0 \
    --epochs "$OPERATOR_EPOCHS" --out "$POLICY_RUN" \
    $( [ -f "$POLICY_RUN/metrics.csv" ] && echo --resume ) > "$POLICY_RUN.log" 2>&1
fi
OPERATOR="goal-directed operator (HER seed 0, epoch $OPERATOR_EPOCHS)"

# 2. The demo sets.
if [ ! -f "$RES/demos/operator/dataset.json" ]; then
  "$BIN" record --source "operator:$POLICY_RUN/policy.json" --operator-camera perfect \
    --wrist from-orientation --task "$TASK" "${tc[@]}" --episodes "$OPERATOR_EPISODES" \
    --seed 100000 --calibrate 10 --operator "$OPERATOR; perfect camera" \
    --out "$RES/demos/operator.partial" | tee "$RES/recording-operator.txt"
  mv "$RES/demos/operator.partial" "$RES/demos/operator"
fi
if [ ! -f "$RES/demos/rl/dataset.json" ] || [ "$(episodes_of "$RES/demos/rl")" -lt "$RL_DEMO_EPISODES" ]; then
  "$BIN" rollout --policy "$POLICY_RUN" --episodes "$RL_DEMO_EPISODES" \
    --max-attempts $((20 * RL_DEMO_EPISODES)) --out "$RES/demos/rl" | tee "$RES/recording-rl.txt"
fi
sets=("$RES/demos/operator" "$RES/demos/rl")
if [ -f "$REAL_VIDEO" ]; then
  if [ ! -f "$RES/demos/hindsight/dataset.json" ]; then
    rm -rf "$RES/demos/hindsight.partial"; : > "$RES/recording-hindsight.txt"
    for scale in 1.0 1.2; do
      "$BIN" record --video "$REAL_VIDEO" --scale "$scale" --task "$TASK" "${tc[@]}" --hindsight-goals \
        --out "$RES/demos/hindsight.partial" | tee -a "$RES/recording-hindsight.txt"
    done
    mv "$RES/demos/hindsight.partial" "$RES/demos/hindsight"
  fi
  sets+=("$RES/demos/hindsight")
fi

# 3. The sets side by side.
"$BIN" demos compare "${sets[@]}" --png "$RES/demos_compare.png" | tee "$RES/demos_compare.txt"
if [ "${STOP_AFTER:-}" = demos ]; then
  echo "thesis-task teleop study: demo sets done in $(( ($(date +%s) - start) / 60 )) min (STOP_AFTER=demos)"
  exit 0
fi

# 4. The sweeps, then the stage tables over all their runs.
for s in sweep sweep-ddpgfd sweep-ablation-gail-weight-0 sweep-ablation-expert-ratio-0 sweep-rl; do
  "$BIN" sweep --config "$SWEEPS/$s.toml" --parallel "$PARALLEL" > /dev/null
done
runs="$RES/runs/$TASK"
stage=$(sed -n 's/^stage_epochs *= *//p' "$SWEEPS/sweep.toml")
"$BIN" compare "$runs" --baseline her --stage-epochs "$stage" --out "$runs/compare" \
  | tee "$RES/stages-vs-her.md"
"$BIN" compare "$runs" --baseline goal-gail --stage-epochs "$stage" --out "$runs/compare-vs-goal-gail" \
  | tee "$RES/stages-vs-goal-gail.md"

# 5. The discriminator at both rates.
mkdir -p "$RES/d-rate"
d_sets=(operator)
[ -f "$RES/demos/hindsight/dataset.json" ] && d_sets+=(hindsight)
for set in "${d_sets[@]}"; do
  for rate in per-episode 40-per-cycle; do
    out="$RES/d-rate/$set-$rate"
    cfg="$SWEEPS/train.toml"
    if [ "$rate" = 40-per-cycle ]; then
      cfg="$RES/d-rate/train-40-per-cycle.toml"
      sed 's/^disc_batches_per_episode = .*/disc_batches = 40/' "$SWEEPS/train.toml" > "$cfg"
    fi
    if [ "$(tail -n +2 "$out/metrics.csv" 2>/dev/null | wc -l)" -lt "$D_RATE_EPOCHS" ]; then
      "$BIN" train --task "$TASK" "${tc[@]}" --method goal-gail --demos "$RES/demos/$set" --config "$cfg" \
        --seed 0 --epochs "$D_RATE_EPOCHS" --out "$out" \
        $( [ -f "$out/metrics.csv" ] && echo --resume ) > "$out.log" 2>&1
    fi
  done
done
# 6. The operator filmed and tracked by MediaPipe: its success rate (failures kept, not
#    trained on).
if [ ! -f "$RES/demos/operator-mediapipe/dataset.json" ]; then
  "$BIN" record --source "operator:$POLICY_RUN/policy.json" --operator-camera mediapipe \
    --wrist from-orientation --task "$TASK" "${tc[@]}" --episodes "$OPERATOR_MP_EPISODES" \
    --seed 100000 --calibrate 10 --keep-failures --operator "$OPERATOR; MediaPipe" \
    --out "$RES/demos/operator-mediapipe.partial" | tee "$RES/recording-operator-mediapipe.txt"
  mv "$RES/demos/operator-mediapipe.partial" "$RES/demos/operator-mediapipe"
fi
echo "thesis-task teleop study: done in $(( ($(date +%s) - start) / 60 )) min; tables under $RES"
