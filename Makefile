# flowbench: the README's two commands are `make bench` and `make test`; both set up what they need.
PYTHON ?= python3
VENV ?= .venv
CARGO ?= cargo
APT_PACKAGES := libegl1 libegl-mesa0 libgl1-mesa-dri libgles2 libosmesa6 libvulkan1 chromium
# SAPIEN renders through Vulkan and needs VK_KHR_external_semaphore_fd, which Debian 12's Mesa 22.3
# lavapipe lacks ("failed to find a rendering device"); Mesa 25 from bookworm-backports has it. It
# also replaces the llvmpipe that MuJoCo's EGL renders with (docs/backends.md). Pinned.
MESA_VERSION := 25.0.7-2~bpo12+1
BACKPORTS_SOURCES := /etc/apt/sources.list.d/flowbench-bookworm-backports.sources
export PYO3_PYTHON := $(shell command -v $(PYTHON))

.PHONY: setup apt venv own-venv lint-venv build build-tests install bench perf perf-batching soak test test-unit test-e2e test-models test-python lint-python lint-rust fuzz gate leaderboard docs dataset dataset-closed-loop train-venv train train-closed-loop closed-loop-recipe data-scale-train data-scale ablation sim-vs-real controllers clean-venv

setup: apt venv build

# GL and Vulkan for CPU rendering (Mesa's EGL, OSMesa and lavapipe), then the pinned backports Mesa,
# and Chromium for the leaderboard page's browser test. Installs only what is missing, so a second
# run is quick; the backports suite comes from the project's own sources file and is copied only
# when absent.
apt:
	@missing=$$(for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing apt packages: $$missing"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; \
	fi
	@if [ "$$(dpkg-query -W -f='$${Version}' mesa-vulkan-drivers 2>/dev/null)" != "$(MESA_VERSION)" ]; then \
	  echo "installing Mesa $(MESA_VERSION) from bookworm-backports"; \
	  [ -f $(BACKPORTS_SOURCES) ] || cp setup/apt/bookworm-backports.sources $(BACKPORTS_SOURCES); \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq -t bookworm-backports \
	    mesa-vulkan-drivers=$(MESA_VERSION); \
	fi

venv: $(VENV)/.installed

# --no-deps: the lock pins every transitive package; the resolver would otherwise downgrade numpy
# for robosuite's mink pin (docs/backends.md). Then the Python API (python/, docs/python.md),
# editable, so the venv's `import flowbench` is the checkout's; built with the lock's flit_core
# (no build isolation: nothing more from PyPI), which writes nothing into the checkout.
$(VENV)/.installed: requirements.lock python/pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q --disable-pip-version-check --no-deps -r requirements.lock
	$(VENV)/bin/pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e ./python
	touch $@

# A user's own environment, for the end-to-end tests of a sealed plugin run in a Python apart from
# .venv (--sealed-python, tests/e2e/sealed.rs): numpy at the lock's version and one small package
# .venv lacks, from tests/plugins/requirements-own-venv.lock. A few seconds from pip's cache.
OWN_VENV ?= .venv-own
OWN_LOCK := tests/plugins/requirements-own-venv.lock
own-venv: $(OWN_VENV)/.installed

# A venv of only what a lock pins (--no-deps), and its stamp: $(call lock_venv,VENV,LOCK).
define lock_venv
	$(PYTHON) -m venv $(1)
	$(1)/bin/pip install -q --disable-pip-version-check --no-deps -r $(2)
	touch $(1)/.installed
endef

$(OWN_VENV)/.installed: $(OWN_LOCK)
	$(call lock_venv,$(OWN_VENV),$(OWN_LOCK))

# The Python linter, ruff, pinned in requirements-lint.lock: a venv of its own, one wheel.
LINT_VENV ?= .venv-lint
lint-venv: $(LINT_VENV)/.installed

$(LINT_VENV)/.installed: requirements-lint.lock
	$(call lock_venv,$(LINT_VENV),requirements-lint.lock)

build:
	$(CARGO) build --release --locked

build-tests: build
	$(CARGO) test --release --locked --no-run

# `flowbench` on the PATH: the binary `make build` made, copied to $(PREFIX)/bin (default
# ~/.local/bin). A copy, not `cargo install`, which would compile the same binary again in a
# target folder of its own. It finds the project files (flowbench.yaml, tasks.yaml, envs/,
# policies/, .venv) at the checkout it was built from, or FLOWBENCH_ROOT (docs/install.md).
PREFIX ?= $(HOME)/.local
install: setup
	install -D -m 755 target/release/flowbench $(PREFIX)/bin/flowbench
	@echo "installed $(PREFIX)/bin/flowbench; check it with: flowbench doctor"

bench: setup
	./target/release/flowbench run --backend mujoco --model oracle --trials 10

# criterion's pure-Rust and plugin-call benchmarks, then the speed benchmark, which files both
# under results/perf/<date>-<machine>/.
perf: setup
	$(CARGO) bench --locked --features bench --bench pure --bench plugin
	./target/release/flowbench perf

# Batched serving (docs/perf.md, "Batched serving"): served runs of a fixed-cost model with and
# without predict_batch at each worker count, into results/perf/<date>-<machine>/batching/.
perf-batching: setup
	$(VENV)/bin/python benches/batching.py

# A worker's memory over a long run (docs/perf.md, "Soak"): the oracle on every task in turn, 300
# episodes on one worker, per engine, into results/soak/<date>-<machine>/<backend>/ (rss.csv,
# rss.svg, soak.md). 22 and 15 min on a loaded 2-core machine (results/soak/2026-12-24-vm); exit 1
# if a worker grew over 10 % after its warm-up.
soak: setup
	./target/release/flowbench soak --backend mujoco
	./target/release/flowbench soak --backend sapien

# The tests. One build for the binary and the tests (`--no-run` compiles what `make build` left
# alone: the unit-test and end-to-end test executables; Cargo.toml's serde line keeps `cargo build`
# and `cargo test` on the same dependency features, so the crate is not compiled twice), then the
# unit tests beside the end-to-end tests, which run in three processes, one test thread each: the
# embedded interpreter is one per process and each scene's GL context belongs to the thread that
# made it. E2E_SECOND are the second process's filters (SAPIEN's tests, the cross-engine ones, the
# OSC setup's conformance and reversed flow, and the scene templates'), E2E_THIRD the third's (Ray's, the tests that wait
# out a hung worker, plugin or server or a killed server's retries, and the MuJoCo oracle, reachability, the baseline, the
# dataset, the gate and the OSC setup's null model, which make its CPU time the others'); the first
# runs every other test. The filters must not overlap: a test two of them match runs twice.
# Balanced by measured cost: docs/testing.md. The target fails if any process fails.
E2E_SECOND := ::sapien sapien_shader:: conformance::every_task_builds_and_observes_cleanly::mujoco_osc \
	honesty::reversed_flow_fails_every_open_and_close_task::mujoco_osc cross_engine:: cli::a_sapien_run scene_cache::
E2E_THIRD := ray:: runs::a_worker_that_aborts_or_hangs plugins::a_slow_or_dead_server sealed::a_plugin_process_that_dies_or_hangs \
	faults::a_killed_model_server \
	oracle::the_oracle_solves_each_task_and_reruns_identically::mujoco reachability:: baseline:: dataset:: gate:: \
	honesty::the_null_model_fails_every_task::mujoco_osc
# The venvs install (pip: mostly one core, unpacking and byte-compiling) while Cargo compiles the
# binary and the test executables, so the first `make test` of a clone waits for the longer of the
# two rather than their sum.
# Then the unit, the model and the Python tests and the Python lint run beside the end-to-end
# processes (a minute of CPU that would otherwise be the suite's serial start).
test: apt
	$(MAKE) -j3 venv train-venv own-venv lint-venv build-tests
	$(MAKE) -j2 test-unit test-e2e

test-unit: build-tests venv train-venv
	$(CARGO) test --release --locked --lib -- --test-threads=1
	$(MAKE) test-models
	$(MAKE) test-python
	$(MAKE) lint-python
	$(MAKE) lint-rust

test-e2e: build-tests venv own-venv
	CARGO="$(CARGO)" setup/test-e2e.sh "$(E2E_SECOND)" "$(E2E_THIRD)"

# The property tests of the parsers (docs/testing.md, "Generated bad input": the tasks file, the
# config and --set, sweep files, the model replies, the npz shards) with FUZZ_SCALE times the
# generated cases `make test` runs of each (PROPTEST_CASES=N for exactly N each); no engine.
FUZZ_SCALE ?= 20
fuzz: build-tests
	FLOWBENCH_FUZZ_SCALE=$(FUZZ_SCALE) $(CARGO) test --release --locked --lib _fuzz:: -- --test-threads=1

# The learned baseline's own tests: its numpy side with the project venv (what a run loads), and
# the training smoke test with the training venv (JAX).
test-models:
	cd models && OPENBLAS_NUM_THREADS=1 ../$(VENV)/bin/python -m unittest discover -s scaleflow/tests -t . -p 'test_*.py'
	cd models && OPENBLAS_NUM_THREADS=1 ../$(TRAIN_VENV)/bin/python -m unittest scaleflow.tests.training_smoke

# The Python glue's and the Python API's own tests, with the project venv: envs/tests/ from the
# root (MuJoCo's models, robosuite's scene, the SAPIEN builder's parts that need no renderer), and
# python/tests/ with the checkout's python/src first on the path, whichever flowbench the venv has.
test-python: venv
	OPENBLAS_NUM_THREADS=1 $(VENV)/bin/python -m unittest discover -s envs/tests -t . -p 'test_*.py'
	cd python && OPENBLAS_NUM_THREADS=1 PYTHONPATH=src ../$(VENV)/bin/python -m unittest discover -s tests -t . -p 'test_*.py'

# ruff on every Python file of the checkout, with ruff.toml's rules (docs/testing.md, "Python").
lint-python: lint-venv
	$(LINT_VENV)/bin/ruff check .

# Clippy on every target with its warnings as errors, and rustfmt's check (rustfmt.toml). Clippy
# checks the dependencies once into target/ (about a minute of a fresh clone's CPU).
lint-rust:
	$(CARGO) clippy --release --locked --all-targets -- -D warnings
	$(CARGO) fmt --all -- --check

# The regression gate as a user's CI runs it: sweeps/ci-gate.yaml (the oracle on the committed
# ci-gate baseline's tasks, trials and seed), then `gate` on its one point (exit 1 on a
# significant drop). 4 tasks × 3 trials: a 50-point drop is 6 one-way pairs, which the one-sided
# exact McNemar test detects (p = 1/64).
gate: setup
	./target/release/flowbench sweep sweeps/ci-gate.yaml --out results/sweeps/ci-gate
	./target/release/flowbench gate --baseline results/baselines/ci-gate --run results/sweeps/ci-gate/oracle

# The committed leaderboard: sweeps/leaderboard.yaml (the oracle, the noisy oracle at σ = 2 cm,
# the surface-normal example plugin and the learned baseline, 18 tasks × 10 trials each) into results/leaderboard-runs/,
# then results/leaderboard.md and .html from those runs. A rerun resumes the sweep.
leaderboard: setup
	./target/release/flowbench sweep sweeps/leaderboard.yaml --out results/leaderboard-runs
	./target/release/flowbench leaderboard results/leaderboard-runs --out results

# docs/tasks.md from the task descriptions in tasks.yaml (a test checks the two agree). Needs only
# the binary: listing tasks runs no engine.
docs: build
	./target/release/flowbench list --long --markdown > docs/tasks.md

# The reference flow-label dataset (docs/dataset.md): every task on MuJoCo, the hand proxy, seed 0,
# 448 training clips per task (8,064 from 2,016 scenes, four clips a scene), 16 validation and 16
# test clips per task, into data/reference/ (git-ignored, about 0.7 GB; a rerun resumes it). Its
# manifest and first test shard are committed under results/datasets/reference/, and a test
# remakes that shard byte for byte.
DATASET_DIR ?= data/reference
DATASET_JOBS ?= 2
dataset: setup
	./target/release/flowbench export --clips-per-task 448 --val 16 --test 16 --clips-per-scene 4 --clips-per-shard 64 --seed 0 --jobs $(DATASET_JOBS) --out $(DATASET_DIR)
	mkdir -p results/datasets/reference
	cp $(DATASET_DIR)/manifest.json results/datasets/reference/manifest.json
	cp $(DATASET_DIR)/test/shard-00000.npz results/datasets/reference/test-shard-00000.npz

# The closed loop's recipe (docs/baseline.md, "a second recipe"): the same scenes and counts, the
# Panda at the grasp pose cut out by the evaluation's robot mask, candidates from the closed loop's
# query ball around the gripper. Into data/closed-loop/ (git-ignored); its manifest is committed.
CLOSED_LOOP_DIR ?= data/closed-loop
dataset-closed-loop: setup
	./target/release/flowbench export --clips-per-task 448 --val 16 --test 16 --clips-per-scene 4 --clips-per-shard 64 --seed 0 --jobs $(DATASET_JOBS) \
	  --embodiment robot-masked --candidates-from near-gripper --out $(CLOSED_LOOP_DIR)
	mkdir -p results/datasets/closed-loop
	cp $(CLOSED_LOOP_DIR)/manifest.json results/datasets/closed-loop/manifest.json

# The training venv (JAX on the CPU, docs/baseline.md): apart from .venv, so a user who only
# evaluates installs none of it.
TRAIN_VENV ?= .venv-train
train-venv: $(TRAIN_VENV)/.installed

$(TRAIN_VENV)/.installed: requirements-train.lock
	$(call lock_venv,$(TRAIN_VENV),requirements-train.lock)

# The learned baseline's four training variants (the paper's augmentation ablation), seed 0, one
# common budget of TRAIN_STEPS steps of 32 clips each, on the reference dataset, one training at a
# time (two at once on two cores make each slower than both in turn). Each variant's weights.npz,
# train.json and loss.svg go to models/scaleflow/weights/VARIANT/. A training checkpoints every
# 250 steps (VARIANT/checkpoint.npz) and a rerun resumes it bit for bit; a finished variant is not
# trained again. TRAIN_STOP_AFTER=N stops each after N more steps (a session's share). One BLAS
# thread: the validation pass is numpy, and XLA keeps the cores.
TRAIN_STEPS ?= 10000
TRAIN_VARIANTS := full no-rebalance no-hma no-qps
TRAIN_STOP_AFTER ?=
train: train-venv
	@[ -f $(DATASET_DIR)/manifest.json ] || $(MAKE) dataset
	for v in $(TRAIN_VARIANTS); do \
	  (cd models && OPENBLAS_NUM_THREADS=1 ../$(TRAIN_VENV)/bin/python -m scaleflow.train --data ../$(DATASET_DIR) \
	    --out scaleflow/weights/$$v --variant $$v --steps $(TRAIN_STEPS) --eval-every 500 --seed 0 \
	    $(if $(TRAIN_STOP_AFTER),--stop-after $(TRAIN_STOP_AFTER))) || exit 1; \
	done

# The closed loop's recipe trained (docs/baseline.md, "a second recipe"): the full variant's
# augmentations, budget and seed on data/closed-loop/ (`make dataset-closed-loop`) instead of the
# reference dataset, into models/scaleflow/weights/closed-loop/. Resumes; TRAIN_STOP_AFTER as above.
train-closed-loop: train-venv
	@[ -f $(CLOSED_LOOP_DIR)/manifest.json ] || $(MAKE) dataset-closed-loop
	cd models && OPENBLAS_NUM_THREADS=1 ../$(TRAIN_VENV)/bin/python -m scaleflow.train --data ../$(CLOSED_LOOP_DIR) \
	  --out scaleflow/weights/closed-loop --variant full --steps $(TRAIN_STEPS) --eval-every 500 --seed 0 \
	  $(if $(TRAIN_STOP_AFTER),--stop-after $(TRAIN_STOP_AFTER))

# The closed loop's recipe evaluated (results/closed-loop-recipe/): its weights on the main benchmark
# (MuJoCo 18 x 10, a leaderboard run beside the paper's recipe) and on SAPIEN (17 x 10), each paired
# trial by trial with the paper's recipe (`compare`), and both weights' offline scores on both
# datasets' test splits. Each run resumes.
CLOSED_LOOP_MODEL := baseline:models/scaleflow/weights/closed-loop/weights.npz
CLOSED_LOOP_RESULTS := results/closed-loop-recipe
closed-loop-recipe: setup
	./target/release/flowbench run --model $(CLOSED_LOOP_MODEL) --backend mujoco --trials 10 --out results/leaderboard-runs/closed-loop-recipe
	./target/release/flowbench run --model $(CLOSED_LOOP_MODEL) --backend sapien --trials 10 --out $(CLOSED_LOOP_RESULTS)/sapien
	./target/release/flowbench compare results/leaderboard-runs/baseline results/leaderboard-runs/closed-loop-recipe --out $(CLOSED_LOOP_RESULTS)/compare-mujoco
	./target/release/flowbench compare results/sim-vs-real/baseline-sapien $(CLOSED_LOOP_RESULTS)/sapien --out $(CLOSED_LOOP_RESULTS)/compare-sapien
	for w in full closed-loop; do for d in reference closed-loop; do \
	  ./target/release/flowbench score --model baseline:models/scaleflow/weights/$$w/weights.npz --data data/$$d --split test \
	    --out $(CLOSED_LOOP_RESULTS)/scores/$$w-on-$$d || exit 1; \
	done; done

# The data-scale study's trainings (results/data-scale/): the full recipe on the first 504 and
# 2,016 of the reference dataset's 8,064 training clips (1/16 and 1/4; the shards interleave the
# tasks scene by scene, so every subset holds each task's clips alike) at the full model's budget
# and seed; all 8,064 is weights/full. Each resumes from its checkpoint; TRAIN_STOP_AFTER as above.
DATA_SCALE_CLIPS := 504 2016
data-scale-train: train-venv
	@[ -f $(DATASET_DIR)/manifest.json ] || $(MAKE) dataset
	for n in $(DATA_SCALE_CLIPS); do \
	  (cd models && OPENBLAS_NUM_THREADS=1 ../$(TRAIN_VENV)/bin/python -m scaleflow.train --data ../$(DATASET_DIR) \
	    --out scaleflow/weights/data-scale/clips-$$n --variant full --train-clips $$n --steps $(TRAIN_STEPS) \
	    --eval-every 500 --seed 0 $(if $(TRAIN_STOP_AFTER),--stop-after $(TRAIN_STOP_AFTER))) || exit 1; \
	done

# The data-scale study itself (results/data-scale/): sweeps/data-scale.yaml (each training's weights on
# the 18 tasks × 10 trials), each weights' offline score on the reference test split, and the table
# and plot of both against the number of training clips (models/scaleflow/data_scale.py). Resumes.
DATA_SCALE_DIR := results/data-scale
data-scale: setup
	./target/release/flowbench sweep sweeps/data-scale.yaml --out $(DATA_SCALE_DIR)
	for p in clips=8064:full clips=2016:data-scale/clips-2016 clips=504:data-scale/clips-504; do \
	  ./target/release/flowbench score --model baseline:models/scaleflow/weights/$${p#*:}/weights.npz --data $(DATASET_DIR) \
	    --split test --out $(DATA_SCALE_DIR)/scores/$${p%%:*} || exit 1; \
	done
	cd models && ../$(VENV)/bin/python -m scaleflow.data_scale --dir ../$(DATA_SCALE_DIR) --root ..

# The baseline on the paper's tasks (MuJoCo 18 × 10 beside the leaderboard's runs, SAPIEN 17 × 10),
# the four training variants on the paper's ablation tasks × 30 trials (seed 0: every variant meets
# the same 30 scenes, so they pair trial by trial), and the report of both against the real robot.
# Each run resumes if interrupted.
ABLATION_RUNS ?= results/sim-vs-real/ablation
ABLATION_CONTROLLER ?=
ablation: setup
	for v in $(TRAIN_VARIANTS); do \
	  ./target/release/flowbench run --model baseline:models/scaleflow/weights/$$v/weights.npz --backend mujoco \
	    $(if $(ABLATION_CONTROLLER),--controller $(ABLATION_CONTROLLER)) --tasks safe-open,drawer-close --trials 30 --seed 0 --jobs 2 \
	    --out $(ABLATION_RUNS)/$$v || exit 1; \
	done
sim-vs-real: setup
	./target/release/flowbench run --model baseline --backend mujoco --trials 10 --out results/leaderboard-runs/baseline
	./target/release/flowbench run --model baseline --backend sapien --trials 10 --out results/sim-vs-real/baseline-sapien
	$(MAKE) ablation
	./target/release/flowbench sim-vs-real --tasks-run results/leaderboard-runs/baseline \
	  --tasks-run results/sim-vs-real/baseline-sapien --ablation $(ABLATION_RUNS) --out results/sim-vs-real

# The controller study (docs/controllers.md, results/controllers/): sweeps/controllers.yaml's five
# policies on every task × 10 trials under each controller on each engine (results/controllers/
# ENGINE-CONTROLLER/), the paper's ablation under each controller (ablation-CONTROLLER/), and each
# controller's report against the real robot (report-CONTROLLER/), and each policy's paired test of
# one controller against the other (compare/). Every run resumes.
STUDY_CONTROLLERS := joint osc
STUDY_MODELS := oracle noisy-sigma2 noisy-structured surface-normal baseline
controllers: setup
	for b in mujoco sapien; do for c in $(STUDY_CONTROLLERS); do \
	  ./target/release/flowbench sweep sweeps/controllers.yaml --set run.backend=$$b --set control.controller=$$c \
	    --jobs 2 --out results/controllers/$$b-$$c || exit 1; \
	done; done
	for b in mujoco sapien; do for m in $(STUDY_MODELS); do \
	  ./target/release/flowbench compare results/controllers/$$b-joint/$$m results/controllers/$$b-osc/$$m \
	    --out results/controllers/compare/$$b-$$m || exit 1; \
	done; done
	for c in $(STUDY_CONTROLLERS); do \
	  $(MAKE) ablation ABLATION_RUNS=results/controllers/ablation-$$c ABLATION_CONTROLLER=$$c || exit 1; \
	  ./target/release/flowbench sim-vs-real $(foreach b,mujoco sapien,$(foreach m,$(STUDY_MODELS),--tasks-run results/controllers/$(b)-$$c/$(m))) \
	    --ablation results/controllers/ablation-$$c --out results/controllers/report-$$c || exit 1; \
	done
	for v in $(TRAIN_VARIANTS); do \
	  ./target/release/flowbench compare results/controllers/ablation-joint/$$v results/controllers/ablation-osc/$$v \
	    --out results/controllers/compare/ablation-$$v || exit 1; \
	done

clean-venv:
	rm -rf $(VENV)
