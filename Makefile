# Everything a fresh machine needs: `make demo` runs the main job on bundled data,
# `make test` runs the whole test suite. Both create .venv and install into it first.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: setup demo test lint bench bench-peers peers-venv blender-addon

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[test,blender,bench]"
	touch $@

# the main job on bundled data: warp the bundled posture library toward a sphere of
# target directions (USD + robot-style CSV in out/), then the skeleton-C error table
demo: setup
	$(BIN)/erik warp assets/libraries/lamp6_expressive.usda --targets assets/targets/sphere.csv --out out/warped.usda --csv out/warped.csv
	$(BIN)/erik demo

# lint and type check first (seconds), then the whole suite
test: lint
	$(BIN)/python -m pytest -q

lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

bench: setup
	$(BIN)/python benchmarks/solve_speed.py

# ERIK beside mink and roboticstoolbox on the same samples (benchmarks/peer_ik.py). The
# peers need numpy >= 2, erik's venv pins numpy < 2 (bpy): they get their own venv.
PEERS ?= .venv-peers
peers-venv: $(PEERS)/.installed

$(PEERS)/.installed:
	$(PYTHON) -m venv $(PEERS)
	$(PEERS)/bin/python -m pip install -q "mink==1.3.0" "mujoco==4.0.1" "roboticstoolbox-python==1.5.0"
	touch $@

bench-peers: setup peers-venv
	$(BIN)/python benchmarks/peer_ik.py erik --samples 200 --out runs/peers.npz
	$(PEERS)/bin/python benchmarks/peer_ik.py peers --data runs/peers.npz
	$(PEERS)/bin/python benchmarks/peer_ik.py report --data runs/peers.npz

# the Blender extension zip (docs/blender.md): dist/erik_ik-<version>.zip
blender-addon: setup
	$(BIN)/python plugin/build.py
