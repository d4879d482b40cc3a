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
echo "== 7. learning from demonstration: point-push, 50 scripted demos, DDPG+HER vs DDPGfD+HER (about a minute)"
PUSH='{"grip": true, "horizon": 30, "threshold": 0.1, "goal_range": 0.6}'
rm -rf "$OUT/push-demos" "$OUT/runs"
"$BIN" expert --task-config "$PUSH" --episodes 50 --out "$OUT/push-demos"
cat > "$OUT/push.toml" <<'TOML'
# A small budget for the demo; the thesis's settings are the defaults.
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
TOML
EPOCHS=${DEMO_EPOCHS:-15}
"$BIN" train --task point-push --task-config "$PUSH" --method her --epochs "$EPOCHS" \
    --config "$OUT/push.toml" --out "$OUT/runs/push-her"
"$BIN" train --task point-push --task-config "$PUSH" --method ddpgfd --demos "$OUT/push-demos" \
    --epochs "$EPOCHS" --config "$OUT/push.toml" --out "$OUT/runs/push-ddpgfd"
echo
echo "outputs in $OUT: runs/push-{her,ddpgfd}/curve.png (learning curves), push-demos/, scene.png, synthetic/ (open an episode with: .venv/bin/rerun $OUT/synthetic/episodes/episode_000000.mcap), synthetic_stats.png"
