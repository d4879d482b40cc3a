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
echo "outputs in $OUT: scene.png, synthetic/ (open an episode with: .venv/bin/rerun $OUT/synthetic/episodes/episode_000000.mcap), synthetic_stats.png"
