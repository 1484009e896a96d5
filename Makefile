# Two commands for a fresh machine: `make run` and `make test`. Each builds .venv from this
# project's own files first (Python 3.11, the ROS 2 Jazzy wheels from PyPI, numpy, ...).
PYTHON ?= python3.11
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
# The learner and the world step are compiled (swarm_nf_ros/*/_*.pyx): `pip install -e` builds
# them, and this rebuilds them in place whenever a source changes.
BUILT := $(VENV)/.learner-built
STAMP_TIME := $(shell date +%Y%m%d-%H%M%S)

.PHONY: venv build run train test bench section32 clean

$(STAMP): setup.py setup.cfg package.xml pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[ros,test,build]'
	touch $(STAMP) $(BUILT)

$(BUILT): $(STAMP) swarm_nf_ros/core/_learner.pyx swarm_nf_ros/world/_physics.pyx
	$(PY) setup.py --quiet build_ext --inplace
	touch $(BUILT)

venv: $(BUILT)

build: $(BUILT)

run: $(BUILT)
	$(VENV)/bin/swarm-nf run --scenario paper-b-swarm --episodes 1000 --set world.max_steps=400 \
		--out out/run-paper-b-swarm-$(STAMP_TIME)

train: $(BUILT)
	$(VENV)/bin/swarm-nf train --scenario paper-b-swarm --runs 2 --episodes 150 \
		--out out/paper-b-swarm-$(STAMP_TIME)

test: $(BUILT)
	$(VENV)/bin/mypy
	$(PY) -m pytest -q tests

# Section 3.2 in full: the four presets, 20 runs x 2000 trials each (seeds 0-19; about 10 minutes
# on 2 cores), Fig. 15 (learning curves) and Fig. 13/14 (greedy routes) per arena, and the tables
# of docs/section32.md (report.md), all into out/section32/.
S32 := out/section32
section32: $(BUILT)
	for s in paper-I-individual paper-I-swarm paper-II-individual paper-II-swarm; do \
		$(VENV)/bin/swarm-nf train --scenario $$s --runs 20 --out $(S32)/$$s || exit 1; done
	$(VENV)/bin/swarm-nf compare $(S32)/paper-I-individual/results.json \
		$(S32)/paper-I-swarm/results.json --out $(S32)/fig15_open.png \
		--routes $(S32)/fig13_open_routes.png --title "Simulation I, open square (Fig. 15a)"
	$(VENV)/bin/swarm-nf compare $(S32)/paper-II-individual/results.json \
		$(S32)/paper-II-swarm/results.json --out $(S32)/fig15_maze.png \
		--routes $(S32)/fig14_maze_routes.png --title "Simulation II, maze (Fig. 15b)"
	cd research && ../$(PY) report32.py ../$(S32) > ../$(S32)/report.md && cat ../$(S32)/report.md

bench: $(BUILT)
	$(PY) benchmarks/bench_core.py
	$(PY) benchmarks/bench_ros.py

clean:
	rm -rf $(VENV) build *.egg-info swarm_nf_ros/*/_*.c swarm_nf_ros/*/_*.so
