# Two commands for a fresh machine: `make run` and `make test`. Each builds .venv from this
# project's own files first (Python 3.11, the ROS 2 Jazzy wheels from PyPI, numpy, ...).
PYTHON ?= python3.11
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
STAMP_TIME := $(shell date +%Y%m%d-%H%M%S)

.PHONY: venv run train test bench clean

$(STAMP): setup.py setup.cfg package.xml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[ros,test]'
	touch $(STAMP)

venv: $(STAMP)

run: $(STAMP)
	$(VENV)/bin/swarm-nf run --scenario paper-b-swarm --episodes 300 --set world.max_steps=400 \
		--out out/run-paper-b-swarm-$(STAMP_TIME)

train: $(STAMP)
	$(VENV)/bin/swarm-nf train --scenario paper-b-swarm --runs 2 --episodes 150 \
		--out out/paper-b-swarm-$(STAMP_TIME)

test: $(STAMP)
	$(VENV)/bin/mypy
	$(PY) -m pytest -q tests

bench: $(STAMP)
	$(PY) benchmarks/bench_core.py --paper-a
	$(PY) benchmarks/bench_ros.py

clean:
	rm -rf $(VENV) build *.egg-info
