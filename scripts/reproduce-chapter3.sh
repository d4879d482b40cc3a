#!/usr/bin/env bash
# `make reproduce-chapter3`: the chapter 3 study (REPRODUCTION.md, "chapter 3"): HER, HER+GDP,
# HER+MEP, PSES (future, gdp, mep) and HER+PL-CGS (GMM, MLP) on point-push over seeds 0-4, two
# runs at a time, then the stage tables against HER. Runs resume: run it again after an
# interruption and only the unfinished runs continue.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${DEXLFD_BIN:-target/release/dexlfd}
PARALLEL=${PARALLEL:-2}
start=$(date +%s)
"$BIN" sweep --config experiments/chapter3/point-push.toml --parallel "$PARALLEL"
python3 scripts/chapter3_summary.py results/chapter3/point-push > results/chapter3/summary.md
echo "chapter 3 study: done in $(( ($(date +%s) - start) / 60 )) min; tables under results/chapter3"
