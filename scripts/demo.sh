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
