#!/usr/bin/env bash
# Installs the `dexlfd` Python package (python/dexlfd-py) into a virtual environment as a
# development install: the built extension module is linked into the package as
# dexlfd/_native.so, and a dexlfd.pth file in the venv's site-packages puts the package's
# folder on sys.path. Rebuilding the workspace updates it in place.
#   scripts/install-python-package.sh BUILD_DIR VENV    (BUILD_DIR: target/release, target/debug)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:?build directory, e.g. target/release}
venv=${2:?virtual environment, e.g. .venv}
so="$build/libdexlfd_native.so"
[ -f "$so" ] || { echo "error: $so is missing; build the workspace first (make build)"; exit 1; }
[ -x "$venv/bin/python" ] || { echo "error: $venv is not a virtual environment; run make setup"; exit 1; }
pkg="$PWD/python/dexlfd-py/python"
ln -sfn "$PWD/$so" "$pkg/dexlfd/_native.so"
site=$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
echo "$pkg" > "$site/dexlfd.pth"
"$venv/bin/python" -c 'import dexlfd, gymnasium; gymnasium.make("dexlfd/PointReach-v0").reset(seed=0)' \
  || { echo "error: import dexlfd failed in $venv"; exit 1; }
echo "import dexlfd: installed in $venv (extension module $so)"
