# Set-up and main jobs. `make test` creates .venv, installs the CPU build of torch first
# (torch==2.13.0 lies on this machine's disk; an unpinned torch pulls a multi-GB CUDA build),
# then the project with its test extras, then runs pytest.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: test bench lint install leaderboard reproduce wheel

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	$(PY) -m pytest

leaderboard: $(STAMP)
	$(PY) -m train.leaderboard

reproduce: $(STAMP)
	$(PY) -m train.papers.reproduce all

# A wheel with the rl-zoo hyper-parameters and the zoo agents as package data (into dist/).
# Install it after torch==2.13.0: pip install torch==2.13.0 && pip install "dist/<wheel>[train,baselines,plot]"
wheel: $(STAMP)
	$(PY) -m pip wheel --no-deps --no-build-isolation -w dist .

bench: $(STAMP)
	$(PY) benchmarks/step_throughput.py
	$(PY) benchmarks/vector_throughput.py
	$(PY) benchmarks/synthesis_time.py
	$(PY) benchmarks/leaderboard_time.py
	$(PY) benchmarks/render_fps.py

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
