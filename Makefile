# Every target does its own set-up: a project venv in .venv, installed from pyproject.toml
# with the CPU torch pin of constraints.txt.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
PIP    := $(BIN)/pip install -c constraints.txt
STAMP  := $(VENV)/.installed
SCALE  ?= full
ARGS   ?=

.PHONY: install run test test-slow test-wheel test-core-install test-latex test-browser test-cluster reports bench lint check-numbers clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(PIP) --upgrade pip
	$(PIP) torch==2.13.0
	$(PIP) -e '.[dev,tune,rl]'
	touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	$(BIN)/hebbrun experiment=crash_count $(ARGS)

test: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python -m pytest -q -n auto $(ARGS)

# A regular (non-editable) install outside the checkout runs an experiment and a report
test-wheel:
	bash tests/wheel/check_wheel.sh

# The Hebbian core from the public index alone (no pip.conf, no local wheel folder), without
# the [rl] extra: torch not installed, a Hebbian experiment runs, PPO is refused in one line
test-core-install:
	bash tests/wheel/check_core_install.sh

# A real report's LaTeX through pdflatex (installs Debian's texlive-latex-* when missing)
test-latex: $(STAMP)
	bash tests/latex/check_latex.sh

# A real report's index.html in headless Chromium (installs Debian's chromium when missing)
test-browser: $(STAMP)
	HEBBRUN_SCREENSHOT="$${HEBBRUN_SCREENSHOT:-results/report-screenshot.png}" bash tests/browser/check_report.sh

# A single-node Slurm cluster on this machine (root, Debian 12), then the tests marked cluster
test-cluster: $(STAMP)
	bash tests/cluster/slurm-up.sh
	OMP_NUM_THREADS=1 $(BIN)/python -m pytest -q -m cluster tests/cluster $(ARGS)

test-slow: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python -m pytest -q -m slow $(ARGS)

reports: $(STAMP)
	$(BIN)/python -m hebbrun.report.make_reports --scale $(SCALE) $(ARGS)

bench: $(STAMP)
	$(BIN)/python benchmarks/run_all.py $(ARGS)

# Every preset at a reduced scale against the recorded CSV fingerprints (no number moved)
check-numbers: $(STAMP)
	$(BIN)/python tests/regression/preset_digests.py --check tests/regression/preset_digests.json

lint: $(STAMP)
	$(BIN)/ruff check hebbrun hydra_plugins tests benchmarks

clean:
	rm -rf $(VENV) build *.egg-info
