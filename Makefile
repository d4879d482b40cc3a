# dexlfd — every set-up step lives here, so a fresh clone needs only `make demo` / `make test`.
#
#   make demo    the main job end to end on embedded defaults (sets everything up first)
#   make test    all tests (sets everything up first)
#   make setup   the Python virtual environment (.venv) from the pinned requirements
#   make build   the one build of the workspace (release profile, every target: make demo, make
#                test, the benchmarks and the studies share it)
#   make bench   the benchmarks; results go in BENCHMARKS.md
#   make bench-sb3   DDPG + HER training speed beside Stable-Baselines3 (own venv, several GB)
#   make ray     Ray for `dexlfd sweep --engine ray` (own venv, .venv-ray; make test needs it)
#   make test-slurm   a sweep's Slurm array submitted to a single-node Slurm cluster
#   make check-deps   the crate dependency rules of ARCHITECTURE.md
#   make check-fmt    the code as rustfmt writes it (make test runs it first)
#   make check-clippy clippy with the workspace's lints, warnings as errors (make test runs it first)
#   make python  `import dexlfd` in .venv (also done by make build and make demo)
#   make wheel   the `dexlfd` Python package as a wheel (maturin) in target/wheels
#   make test-wheel   that wheel installed into a new venv and used from outside the checkout
#   make lerobot     LeRobot and Stable-Baselines3 (own venv, .venv-lerobot, several GB; make
#                    test creates it while the workspace builds)
#   make test-sb3    Stable-Baselines3's HER on a dexlfd Gymnasium env (release build)
#   make test-lerobot   the LeRobot export read back by LeRobot's LeRobotDataset (release build)

SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
VPY := $(VENV)/bin/python
PIP := $(VPY) -m pip --disable-pip-version-check -q
# Installs skip compiling every module to bytecode up front (CPU time while the workspace
# builds beside them); Python compiles the modules it imports on first use.
PIP_INSTALL := install --no-compile
STAMP := $(VENV)/.dexlfd-setup
CARGO ?= cargo
# Tests and the demo build with these; one target directory for everything.
export CARGO_TERM_COLOR ?= never
# One build for every command: the release profile (optimised; build scripts and proc macros
# unoptimised, Cargo.toml) and every target, tests and benchmarks included. Building the tests
# with the binaries makes Cargo resolve the dependencies' features once (with the
# dev-dependencies), so `make demo` after `make test` (or the other way round) rebuilds nothing.
BUILD_FLAGS := --release --workspace --all-targets
BIN := $${CARGO_TARGET_DIR:-target}/release/dexlfd

.PHONY: setup venv zstd vulkan egl fonts chromium ray lerobot test-lerobot build build-dev python wheel test-wheel test-sb3 test test-slurm test-rust test-doc demo bench bench-sb3 reproduce-point-push reproduce-fetchpush reproduce-teleop reproduce-teleop-thesis reproduce-chapter3 check-deps check-fmt check-clippy clean

setup: $(STAMP) vulkan egl fonts

# $(call apt_install,PACKAGE,WHY): installs a Debian package (with sudo unless root), updating
# the package lists once if the first try fails.
apt_install = SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -q $(1) >/dev/null || \
	  { $$SUDO apt-get update -q >/dev/null && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -q $(1) >/dev/null; } || \
	  { echo "error: could not install $(1) ($(2))"; exit 1; }

# The headless rerun viewer (screenshots in `make test`, `dexlfd view --screenshot`) renders
# with Mesa's software Vulkan driver (lavapipe) when there is no GPU.
LVP_ICD := $(wildcard /usr/share/vulkan/icd.d/lvp_icd*.json)
vulkan:
ifeq ($(LVP_ICD),)
	@echo "installing Mesa's software Vulkan driver (mesa-vulkan-drivers) for the headless rerun viewer"
	@$(call apt_install,mesa-vulkan-drivers,needed for headless rerun screenshots)
else
	@true
endif

# `--render` on record/rollout/eval: MuJoCo renders offscreen through EGL; without a GPU, Mesa's
# EGL with its software rasteriser (llvmpipe).
EGL_MESA := $(wildcard /usr/lib/*/libEGL_mesa.so.0)
egl:
ifeq ($(EGL_MESA),)
	@echo "installing Mesa's EGL (libegl1 libegl-mesa0 libgl1-mesa-dri) for headless MuJoCo rendering (--render)"
	@$(call apt_install,libegl1 libegl-mesa0 libgl1-mesa-dri,needed by --render on the MuJoCo tasks)
else
	@true
endif

# The MCAP datasets' zstd: Debian's libzstd (libzstd-dev, found through pkg-config) instead of
# zstd's C sources, which took 3.7 CPU-minutes of a cold build, on its critical path (every
# workspace crate waited for them). `cargo` run by hand without this variable compiles the
# bundled sources as before.
ZSTD_PC := $(shell pkg-config --exists libzstd 2>/dev/null && echo yes)
zstd:
ifeq ($(ZSTD_PC),)
	@echo "installing libzstd-dev and pkg-config (the system zstd for the MCAP datasets)"
	@$(call apt_install,libzstd-dev pkg-config,needed to link the system zstd)
else
	@true
endif
export ZSTD_SYS_USE_PKG_CONFIG := 1

# The operator console's browser test (tests/console.rs) and `dexlfd bench console` open the
# console in headless Chromium (Debian's package).
CHROMIUM := $(shell command -v chromium 2>/dev/null || command -v chromium-browser 2>/dev/null)
chromium:
ifeq ($(CHROMIUM),)
	@echo "installing Chromium (Debian's chromium) for the operator console's browser test"
	@$(call apt_install,chromium,needed by the console's browser test)
else
	@true
endif

# Figures (plotters) draw their text with DejaVu Sans (dexlfd_imitation::figures).
FONT := $(wildcard /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf)
fonts:
ifeq ($(FONT),)
	@echo "installing DejaVu Sans (fonts-dejavu-core) for the figures"
	@$(call apt_install,fonts-dejavu-core,or set DEXLFD_FONT to a .ttf file)
else
	@true
endif

# The venv's interpreter alone, without its packages: all the workspace build needs of it (pyo3
# reads its version and LIBDIR), so `make build` and `make test` install the packages while
# the workspace compiles.
venv:
	@command -v $(PYTHON) >/dev/null || { echo "error: $(PYTHON) not found; dexlfd needs CPython 3.11"; exit 1; }
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else 1)' || \
	  { echo "error: dexlfd's pinned packages need CPython 3.11 (found $$($(PYTHON) --version))"; exit 1; }
	@[ -x $(VPY) ] || { echo "creating $(VENV)"; $(PYTHON) -m venv $(VENV); }

$(STAMP): python/requirements.txt python/constraints.txt python/requirements-viewer.txt | venv
	@echo "installing the pinned Python packages into $(VENV) (first time: a few minutes)"
	$(PIP) $(PIP_INSTALL) -r python/requirements.txt -c python/constraints.txt
	@# mediapipe pulls opencv-contrib-python into the same cv2/ as the headless build; the
	@# contrib build needs libGL/X11, so the headless one must be what is installed.
	$(PIP) uninstall -y opencv-contrib-python opencv-python 2>/dev/null || true
	$(PIP) $(PIP_INSTALL) --force-reinstall --no-deps -c python/constraints.txt opencv-python-headless
	$(PIP) $(PIP_INSTALL) --no-deps -r python/requirements-viewer.txt
	@# No usage-data prompt or uploads from the rerun viewer (CI and most labs are offline).
	-@$(VENV)/bin/rerun analytics disable >/dev/null 2>&1
	$(VPY) -c "import cv2, mediapipe, pybullet, mujoco, gymnasium_robotics, mcap, rerun" 2>/dev/null >/dev/null
	@touch $(STAMP)

# $(call side_venv,VENV,REQUIREMENTS,WHAT): VENV created if missing, the pinned REQUIREMENTS
# installed into it (the venvs kept out of .venv's pins: Ray, Stable-Baselines3, LeRobot).
define side_venv
@[ -x $(1)/bin/python ] || { echo "creating $(1)"; $(PYTHON) -m venv $(1); }
@echo "installing the pinned $(3) into $(1)"
$(1)/bin/python -m pip --disable-pip-version-check -q $(PIP_INSTALL) -r $(2)
endef

# Ray for `dexlfd sweep --engine ray`, in its own venv (about 300 MB, 30 s from the package
# registry): the sweep's driver process embeds its interpreter instead of .venv's.
RAY_VENV := .venv-ray
RAY_STAMP := $(RAY_VENV)/.dexlfd-ray
ray: $(RAY_STAMP)
$(RAY_STAMP): python/requirements-ray.txt
	$(call side_venv,$(RAY_VENV),python/requirements-ray.txt,Ray)
	$(RAY_VENV)/bin/python -c "import ray" >/dev/null
	@touch $@

# $(call build_beside,TARGETS): the workspace build, with `make TARGETS` (set-up steps that
# need no build: pip installs, apt packages) run beside it; their output goes to
# out/setup.log, shown when they fail.
define build_beside
@mkdir -p out
@echo "make $(1) beside the build (log: out/setup.log)"
@$(MAKE) --no-print-directory $(1) > out/setup.log 2>&1 & s=$$!; \
  $(CARGO) build $(BUILD_FLAGS); built=$$?; \
  wait $$s || { echo "error: make $(1) failed (out/setup.log):"; tail -n 30 out/setup.log; exit 1; }; \
  exit $$built
@bash scripts/install-python-package.sh target/release $(VENV)
endef

build: venv zstd
	$(call build_beside,setup)

# `import dexlfd` in .venv (python/dexlfd-py): the release build's extension module, linked in.
python: build

# The `dexlfd` Python package as a wheel (maturin, release profile) in target/wheels, to
# `pip install` into another venv of this machine's Python (python/dexlfd-py/pyproject.toml).
# The first build takes minutes: building the package alone resolves its dependencies'
# features apart from the workspace's.
MATURIN := maturin==1.16.0
wheel: setup zstd
	@$(VENV)/bin/maturin --version 2>/dev/null | grep -q "$(subst ==, ,$(MATURIN))" || { echo "installing $(MATURIN) into $(VENV)"; $(PIP) $(PIP_INSTALL) $(MATURIN); }
	$(VENV)/bin/maturin build --release -m python/dexlfd-py/Cargo.toml -i $(VPY) --out target/wheels

# That wheel installed into a new venv and used from outside the checkout.
test-wheel: wheel build
	bash scripts/check-wheel.sh

build-dev: build

# cargo nextest when it is installed, else cargo test.
TEST_RUN = $(shell $(CARGO) nextest --version >/dev/null 2>&1 && echo "nextest run" || echo test)

# .venv-lerobot (torch, LeRobot, Stable-Baselines3: several GB from the package registry) is
# created in the background while the workspace builds: two of the tests run in it.
test: venv zstd chromium check-deps check-fmt check-clippy
	@mkdir -p out
	@echo "make lerobot in the background while the workspace builds (log: out/venv-lerobot.log)"
	@$(MAKE) --no-print-directory lerobot > out/venv-lerobot.log 2>&1 & echo $$! > out/venv-lerobot.pid
	$(call build_beside,setup ray)
	@while kill -0 $$(cat out/venv-lerobot.pid) 2>/dev/null; do sleep 2; done; \
	  [ -f $(LEROBOT_STAMP) ] || { echo "error: make lerobot failed:"; tail -n 20 out/venv-lerobot.log; exit 1; }
	$(CARGO) $(TEST_RUN) --release --workspace --no-fail-fast
	$(CARGO) test --release --workspace --doc
	@# The binary the build just made (`cargo run` alone would resolve features without the
	@# dev-dependencies and build the binary again).
	$(BIN) doctor
	@echo "make demo, reduced (the same build's binary, 5 epochs per run): every stage runs"
	@mkdir -p out
	DEXLFD_BIN=$(BIN) DEMO_EPOCHS=5 DEMO_OUT=out/demo-ci \
	  bash scripts/demo.sh > out/demo-ci.log 2>&1 || { tail -n 40 out/demo-ci.log; exit 1; }
	@tail -n 3 out/demo-ci.log

# A sweep's Slurm job array submitted for real to a single-node Slurm cluster started for the
# test (Debian's slurmctld, slurmd and munge; needs root or sudo to install them, and runs
# slurmd as root). Not part of make test: it needs those daemons.
test-slurm: setup zstd
	@command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v sbatch >/dev/null && command -v munged >/dev/null || \
	  { echo "installing Slurm and munge (slurmctld slurmd slurm-client munge)"; $(call apt_install,slurmctld slurmd slurm-client munge,needed by make test-slurm); }
	$(CARGO) build $(BUILD_FLAGS)
	DEXLFD_BIN=$(BIN) bash scripts/test-slurm.sh

# The point-push study (REPRODUCTION.md): demo sets, two sweeps, stage tables; resumable.
reproduce-point-push: build
	bash scripts/reproduce-point-push.sh

# The FetchPush study (REPRODUCTION.md, thesis Tables 4.1-4.2): about 7.5 hours; resumable.
reproduce-fetchpush: build
	bash scripts/reproduce-fetchpush.sh

# The teleop study (REPRODUCTION.md, "teleop", thesis Table 4.3): demos from hand video, RL
# demos, four methods on both; resumable.
reproduce-teleop: build
	bash scripts/reproduce-teleop.sh

# The teleop study on the thesis's own task with goal-directed operator demos (REPRODUCTION.md,
# "teleop on shadow-block-thesis"); resumable, about 10 hours of two-core compute.
reproduce-teleop-thesis: build
	bash scripts/reproduce-teleop-thesis.sh

# The chapter 3 study (REPRODUCTION.md): GDP, MEP, PSES, PL-CGS against HER; resumable.
reproduce-chapter3: build
	bash scripts/reproduce-chapter3.sh

# make demo VIDEO=path/to/hand.mp4 records demos from your video instead of the synthetic one.
demo: build
	VIDEO="$(VIDEO)" bash scripts/demo.sh

bench: build chromium
	$(CARGO) bench --workspace
	target/release/dexlfd bench view
	target/release/dexlfd bench retarget
	target/release/dexlfd bench console
	target/release/dexlfd bench console --viewer
	target/release/dexlfd bench env --task shadow-block-rotate-xyz
	target/release/dexlfd bench env --task gym:FetchPush-v4
	target/release/dexlfd bench train
	target/release/dexlfd bench train --task point-push --batch 5120 --cycles 1 --updates 40 --threads 1
	target/release/dexlfd bench train --task point-push --batch 5120 --cycles 1 --updates 40 --threads 2

# The Stable-Baselines3 anchor of `dexlfd bench train`, in its own venv (torch is several GB and
# stays out of .venv). Alternates the two, three times each, one thread each.
BENCH_VENV := .venv-bench
$(BENCH_VENV)/.dexlfd-bench: python/bench/requirements-sb3.txt
	$(call side_venv,$(BENCH_VENV),python/bench/requirements-sb3.txt,Stable-Baselines3 (several GB the first time))
	@touch $@

# LeRobot for `dexlfd dataset export --format lerobot`, in its own venv (.venv-lerobot, several
# GB: LeRobot needs numpy 2 and torch, which .venv cannot hold beside MediaPipe's numpy 1), with
# Stable-Baselines3 for the SB3 check on the same torch.
LEROBOT_VENV := .venv-lerobot
LEROBOT_STAMP := $(LEROBOT_VENV)/.dexlfd-lerobot
lerobot: $(LEROBOT_STAMP)
$(LEROBOT_STAMP): python/requirements-lerobot.txt
	$(call side_venv,$(LEROBOT_VENV),python/requirements-lerobot.txt,LeRobot (several GB the first time))
	$(LEROBOT_VENV)/bin/python -c "import lerobot.datasets.lerobot_dataset" >/dev/null
	@touch $@

# The LeRobot export of the release build, read back by LeRobot's LeRobotDataset (make test
# runs it on the test build).
test-lerobot: build $(LEROBOT_STAMP)
	bash scripts/install-python-package.sh target/release $(LEROBOT_VENV)
	$(LEROBOT_VENV)/bin/python python/dexlfd-py/pytests/lerobot_check.py target/release/dexlfd

# Stable-Baselines3's DDPG + HER trains on dexlfd/PointReach-v0 through `import dexlfd`, on the
# release build, in .venv-lerobot (make test runs it on the test build).
test-sb3: build $(LEROBOT_STAMP)
	bash scripts/install-python-package.sh target/release $(LEROBOT_VENV)
	$(LEROBOT_VENV)/bin/python python/dexlfd-py/pytests/sb3_her.py 500

# Each round: dexlfd as shipped, dexlfd stepping the env as gymnasium-robotics ships it (the
# reader SB3's side uses: the training engine's share alone), then SB3.
bench-sb3: build $(BENCH_VENV)/.dexlfd-bench
	@for i in 1 2 3; do \
	  target/release/dexlfd bench train --json; \
	  target/release/dexlfd bench train --task-config '{"stock_joint_reads": true}' --json; \
	  $(BENCH_VENV)/bin/python python/bench/sb3_ddpg_her.py 2>/dev/null; \
	done

check-deps:
	bash scripts/check-deps.sh

# clippy with the workspace's lints (Cargo.toml's [workspace.lints]) on every target, warnings
# as errors; make test runs it before the build.
check-clippy: venv zstd
	$(CARGO) clippy --release --workspace --all-targets --quiet -- -D warnings

# The code as rustfmt writes it (seconds; `cargo fmt --all` fixes it).
check-fmt:
	@$(CARGO) fmt --all --check >/dev/null || { echo "error: the code is not rustfmt-formatted; run cargo fmt --all"; $(CARGO) fmt --all --check | head -n 40; exit 1; }

clean:
	$(CARGO) clean
	rm -rf $(VENV)
