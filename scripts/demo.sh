#!/usr/bin/env bash
# `make demo`: what dexlfd does today, end to end, on embedded defaults (no input needed).
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${DEXLFD_BIN:-target/release/dexlfd}

echo "== 1. the embedded Python environment (.venv)"
"$BIN" doctor
echo
echo "== 2. the Shadow hand model, generated from gymnasium-robotics' MJCF and cached as URDF"
"$BIN" robot info
echo
echo "== 3. our forward kinematics against PyBullet (same URDF) and MuJoCo (original MJCF)"
"$BIN" robot check --samples 50
echo
OUT=${DEMO_OUT:-out/demo}
mkdir -p "$OUT"
echo "== 4. a hand video -> MediaPipe -> retargeting -> the PyBullet Shadow hand -> a demo dataset"
rm -rf "$OUT/hand-demos"
if [ -n "${VIDEO:-}" ]; then
  echo "   your video: $VIDEO"
  HAND=$VIDEO
  CAL=()
else
  echo "   the project's synthetic hand video (the Shadow hand rendered at known joint angles)"
  HAND=$OUT/hand.mp4
  "$BIN" hand-video --out "$HAND" --seconds "${DEMO_VIDEO_SECS:-20}"
  CAL=(--calibrate 10)
fi
# Each episode's goal becomes the block orientation it reached (when the block stayed in the
# hand): any hand motion becomes demos, marked as hindsight demos in their metadata.
"$BIN" record --video "$HAND" --task shadow-block-rotate-z --hindsight-goals "${CAL[@]}" \
    --save-keypoints "$OUT/hand.keypoints.jsonl" --out "$OUT/hand-demos"
"$BIN" dataset validate "$OUT/hand-demos"
echo
echo "== 5. the recorded demos in rerun: a recording (.rrd) and a headless screenshot of the viewer"
"$BIN" view "$OUT/hand-demos" --save "$OUT/hand-demos.rrd" --screenshot "$OUT/hand-demos.png"
echo
echo "== 6. learning from demonstration on point-push: 50 scripted demos; DDPG+HER, DDPGfD+HER,"
echo "      Goal-GAIL and Goal-SGAIL under the thesis's settings (experiments/point-push/train.toml:"
echo "      GAIL weight 0.1, expert ratio 0.3, 40 discriminator batches of 512, gradient penalty),"
echo "      2 seeds side by side, 24 epochs (a few minutes)"
PUSH='{"grip": true, "threshold": 0.1, "horizon": 50, "goal_range": 0.6}'
rm -rf "$OUT/push-demos" "$OUT/runs" "$OUT/compare"
"$BIN" expert --task-config "$PUSH" --episodes 50 --seed 1000000 --out "$OUT/push-demos"
EPOCHS=${DEMO_EPOCHS:-24}
train_seed() {
  for method in her ddpgfd goal-gail goal-sgail; do
    demos=(--demos "$OUT/push-demos")
    [ "$method" = her ] && demos=()
    "$BIN" train --task point-push --task-config "$PUSH" --method "$method" "${demos[@]}" \
        --seed "$1" --epochs "$EPOCHS" --config experiments/point-push/train.toml \
        --out "$OUT/runs/push-$method-s$1" 2>&1 | tail -n 1
  done
}
train_seed 0 & pid=$!
train_seed 1
wait "$pid"
echo
echo "== 7. the demonstrations side by side (thesis Fig. 4.6): optimal, coverage-sub-optimal"
echo "      (the easiest 30% of goals) and teleop-like (those goals, slow and wandering)"
for q in coverage teleop; do
  rm -rf "$OUT/push-demos-$q"
  "$BIN" expert --task-config "$PUSH" --quality "$q" --episodes 50 --seed 1000000 --out "$OUT/push-demos-$q" >/dev/null
done
"$BIN" demos compare "$OUT/push-demos" "$OUT/push-demos-coverage" "$OUT/push-demos-teleop" --png "$OUT/demos_compare.png"
echo
echo "== 8. the comparison: curves over seeds and stage-improvement t-tests against HER"
"$BIN" compare "$OUT/runs" --baseline her --stage-epochs "$(( EPOCHS >= 8 ? EPOCHS / 4 : 1 ))" --out "$OUT/compare"
"$BIN" view "$OUT/runs/push-ddpgfd-s0" --save "$OUT/run.rrd"
# The trained DDPGfD policy acting on its test episodes, as a dataset rerun opens (a rerun of
# the demo replaces the previous one's).
rm -rf "$OUT/eval-ddpgfd"
"$BIN" eval "$OUT/runs/push-ddpgfd-s0" --episodes 10 --out "$OUT/eval-ddpgfd"
"$BIN" view "$OUT/eval-ddpgfd" --save "$OUT/eval-ddpgfd.rrd"
echo
echo "outputs in $OUT:"
echo "  compare/curves.png, compare/stages.md   the comparison (plot and stage t-test table)"
echo "  demos_compare.png                       optimal, coverage and teleop-like demos (Fig. 4.6)"
echo "  runs/                                   one directory per training run"
echo "  hand-demos/, hand-demos.rrd, hand-demos.png   demos recorded from the hand video, in rerun"
echo "  run.rrd                                 a run's learning curves in rerun"
echo "  eval-ddpgfd/, eval-ddpgfd.rrd           the DDPGfD policy's test episodes, in rerun"
echo "open a recording with: .venv/bin/rerun $OUT/hand-demos.rrd (or: $BIN view $OUT/hand-demos)"
