#!/usr/bin/env bash
# `make test-wheel`: installs the wheel of `make wheel` into a new virtual environment (numpy
# and Gymnasium at .venv's pins, nothing else) and uses it from outside the checkout: a
# Gymnasium env, a dataset written by the CLI, the retargeter.
#   scripts/check-wheel.sh [WHEEL]   (default: the newest target/wheels/dexlfd-*.whl)
set -euo pipefail
cd "$(dirname "$0")/.."
wheel=${1:-$(ls -t target/wheels/dexlfd-*.whl 2>/dev/null | head -n 1)}
[ -f "$wheel" ] || { echo "error: no wheel (run make wheel)"; exit 1; }
pin() { sed -n "s/^\($1==[^ ]*\).*/\1/p" python/requirements.txt; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
python3 -m venv "$tmp/venv"
"$tmp/venv/bin/python" -m pip --disable-pip-version-check -q install "$(pin numpy)" "$(pin gymnasium)" "$wheel"
target/release/dexlfd dataset synth --out "$tmp/ds" --episodes 2 --steps 10 >/dev/null
kp=$PWD/../shared/data/human_hand_video.mediapipe.npz
cd "$tmp"
"$tmp/venv/bin/python" - "$tmp/ds" "$kp" <<'EOF'
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import dexlfd

where = Path(dexlfd.__file__).resolve()
assert "site-packages" in where.parts, f"dexlfd was imported from {where}, not the wheel"
env = gym.make("dexlfd/PointReach-v0")
obs, _ = env.reset(seed=0)
obs2, reward, *_ = env.step(env.action_space.sample())
assert set(obs) == {"observation", "achieved_goal", "desired_goal"}
assert reward == env.unwrapped.compute_reward(obs2["achieved_goal"], obs2["desired_goal"], {})
ds = dexlfd.Dataset(sys.argv[1])
assert len(ds) == 2 and len(ds[0]) == 10, (len(ds), len(ds[0]))
kp = np.load(sys.argv[2])["world_landmarks"][0]
j = dexlfd.Retargeter().retarget(kp, t_secs=0.0).joints
assert len(j) == 24 and np.isfinite(j).all()
print(f"the wheel works from {where.parent}: dexlfd {dexlfd.__version__}, {len(dexlfd.ENV_IDS)} envs, "
      f"a dataset of {len(ds)} episodes, 24 joints retargeted")
EOF
