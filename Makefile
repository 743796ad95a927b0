# The two commands a newcomer runs: `make demo` and `make test`. Both create the virtual
# environment on first use and install the project into it. `make check` is the quick lane while
# working: lint, typecheck and the tests not marked slow.

PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

.PHONY: demo test check lint typecheck unit bench compose-check clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,fci]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/tankguard demo

lint: $(STAMP)
	$(BIN)/ruff check src tests

typecheck: $(STAMP)
	$(BIN)/mypy

unit: $(STAMP)
	$(BIN)/pytest

test: lint typecheck unit

check: lint typecheck
	$(BIN)/pytest -m "not slow"

# The image built without a container registry and compose.yaml run 40 s in real time (needs
# dockerd, docker-compose and debootstrap; see docker/compose-check.sh).
compose-check: $(STAMP)
	PYTHON=$(BIN)/python ./docker/compose-check.sh

bench: $(STAMP)
	$(BIN)/tankguard bench loop --json
	$(BIN)/tankguard bench recorder --json
	$(BIN)/tankguard bench plan --json
	$(BIN)/tankguard bench pre-impact --json
	$(BIN)/tankguard bench start --json
	$(BIN)/tankguard bench fci-wire --json

clean:
	rm -rf $(VENV) .mypy_cache .ruff_cache .pytest_cache recordings
