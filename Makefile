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

# Section 3.2 in full (docs/section32.md): on seeds 0-19 and on the fresh block 4000-4019, the
# five presets and the three critic step controls, 20 runs x 2000 trials each; Fig. 15 (learning
# curves) and Fig. 13/14 (greedy routes) per arena; the tables (report.md). All into
# out/section32/ (about 80 minutes on 2 cores).
S32 := out/section32
S32_PRESETS := paper-I-individual paper-I-swarm paper-II-individual paper-II-swarm \
	paper-II-individual-same-learner
# The critic step controls: the product rules alone (departure 22 at paper-II-swarm's width, V
# starting at 100), and each of the two nets with the other's critic step: beta_v 0.3 scaled by
# the ratio of their critic gains on seeds 0-9's greedy routes, 0.756 (rule groups) and 0.253
# (product alone), by research/critic_step.py.
S32_PRODUCT := --scenario paper-II-swarm --set learner.neighbour_rules=product --set learner.v_init=100
S32_PRODUCT_BETA := 0.9
S32_GROUPED_BETA := 0.1
section32: $(BUILT)
	for seed in 0 4000; do d=$(S32)/seeds-$$seed; \
		for s in $(S32_PRESETS); do \
			$(VENV)/bin/swarm-nf train --scenario $$s --runs 20 --seed $$seed --no-plots \
				--out $$d/$$s || exit 1; done; \
		$(VENV)/bin/swarm-nf train $(S32_PRODUCT) --runs 20 --seed $$seed --no-plots \
			--out $$d/step-product || exit 1; \
		$(VENV)/bin/swarm-nf train $(S32_PRODUCT) --set learner.beta_v=$(S32_PRODUCT_BETA) \
			--runs 20 --seed $$seed --no-plots --out $$d/step-product-matched || exit 1; \
		$(VENV)/bin/swarm-nf train --scenario paper-II-swarm --set learner.beta_v=$(S32_GROUPED_BETA) \
			--runs 20 --seed $$seed --no-plots --out $$d/step-grouped-matched || exit 1; \
	done
	$(VENV)/bin/swarm-nf compare $(S32)/seeds-0/paper-I-individual/results.json \
		$(S32)/seeds-0/paper-I-swarm/results.json --out $(S32)/fig15_open.png \
		--routes $(S32)/fig13_open_routes.png --title "Simulation I, open square (Fig. 15a)"
	$(VENV)/bin/swarm-nf compare $(S32)/seeds-0/paper-II-individual/results.json \
		$(S32)/seeds-0/paper-II-swarm/results.json \
		$(S32)/seeds-0/paper-II-individual-same-learner/results.json \
		--label paper-II-individual --label paper-II-swarm \
		--label "same learner, no swarm rewards" \
		--out $(S32)/fig15_maze.png --routes $(S32)/fig14_maze_routes.png \
		--title "Simulation II, maze (Fig. 15b)"
	cd research && ../$(PY) report32.py ../$(S32) > ../$(S32)/report.md && \
		../$(PY) critic_step.py $(foreach s,paper-II-individual paper-II-swarm \
			paper-II-individual-same-learner step-product step-product-matched \
			step-grouped-matched,../$(S32)/seeds-0/$(s)) >> ../$(S32)/report.md && \
		cat ../$(S32)/report.md

bench: $(BUILT)
	$(PY) benchmarks/bench_core.py
	$(PY) benchmarks/bench_ros.py

clean:
	rm -rf $(VENV) build *.egg-info swarm_nf_ros/*/_*.c swarm_nf_ros/*/_*.so
