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
echo "== 4. the PyBullet block-rotation task: steps/s, determinism, spec"
"$BIN" env check --task shadow-block-rotate-xyz --episodes 2
OUT=${DEMO_OUT:-out/demo}
mkdir -p "$OUT"
"$BIN" env render --task shadow-block-rotate-xyz --out "$OUT/scene.png"
echo
echo "== 5. retargeting: speed and tip-vector error on the shared hand video (skipped without ../shared)"
"$BIN" bench retarget --repeat 1
echo
echo "== 6. a demo dataset: synthetic Shadow-hand episodes, validated, summarised"
rm -rf "$OUT/synthetic"
"$BIN" dataset synth --out "$OUT/synthetic" --episodes 10 --steps 99
"$BIN" dataset validate "$OUT/synthetic"
"$BIN" dataset stats "$OUT/synthetic" --png "$OUT/synthetic_stats.png"
echo
echo "== 7. learning from demonstration on point-push: 50 scripted demos; DDPG+HER, DDPGfD+HER,"
echo "      Goal-GAIL and Goal-SGAIL, 2 seeds each, a small budget (a few minutes)"
PUSH='{"grip": true, "horizon": 30, "threshold": 0.1, "goal_range": 0.6}'
rm -rf "$OUT/push-demos" "$OUT/runs" "$OUT/compare"
"$BIN" expert --task-config "$PUSH" --episodes 50 --out "$OUT/push-demos"
cat > "$OUT/push.toml" <<'TOML'
# A small budget for the demo (the defaults are the thesis's settings); the networks of every
# method 64 x 64, batch 128; GAIL weight 0.5 (the thesis's 0.1 is slow at this budget).
cycles = 10
episodes_per_cycle = 4
batches_per_cycle = 40
test_episodes = 20
[her.ddpg]
hidden = [64, 64]
batch_size = 128
[ddpgfd.ddpg]
hidden = [64, 64]
batch_size = 128
[goal_gail]
gail_weight = 0.5
disc_hidden = [64, 64]
disc_batches = 3
disc_batch_size = 128
[goal_gail.ddpg]
hidden = [64, 64]
batch_size = 128
[goal_sgail.gail]
gail_weight = 0.5
disc_hidden = [64, 64]
disc_batches = 3
disc_batch_size = 128
[goal_sgail.gail.ddpg]
hidden = [64, 64]
batch_size = 128
TOML
EPOCHS=${DEMO_EPOCHS:-20}
for seed in 0 1; do
  for method in her ddpgfd goal-gail goal-sgail; do
    demos=(--demos "$OUT/push-demos")
    [ "$method" = her ] && demos=()
    "$BIN" train --task point-push --task-config "$PUSH" --method "$method" "${demos[@]}" \
        --seed "$seed" --epochs "$EPOCHS" --config "$OUT/push.toml" --out "$OUT/runs/push-$method-s$seed" \
        2>&1 | tail -n 1
  done
done
echo
echo "== 8. the demonstrations side by side (thesis Fig. 4.6): optimal vs sub-optimal scripted demos"
rm -rf "$OUT/push-demos-suboptimal"
"$BIN" expert --task-config "$PUSH" --quality suboptimal --episodes 50 --out "$OUT/push-demos-suboptimal" >/dev/null
"$BIN" demos compare "$OUT/push-demos" "$OUT/push-demos-suboptimal" --png "$OUT/demos_compare.png"
echo
echo "== 9. the comparison: curves over seeds and stage-improvement t-tests against HER"
"$BIN" compare "$OUT/runs" --baseline her --stage-epochs 5 --out "$OUT/compare"
echo
echo "outputs in $OUT: compare/curves.png and stages.md (the comparison), demos_compare.png, runs/ (one directory per run), push-demos/, scene.png, synthetic/ (open an episode with: .venv/bin/rerun $OUT/synthetic/episodes/episode_000000.mcap), synthetic_stats.png"
