# QuatLab: `make serve` runs the app, `make test` runs the whole suite.
# Both create .venv if needed and install what is missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
# Two stamps: serving installs only the run-time dependencies; the test extra
# (pytest, Playwright, scipy, schemathesis...) comes with `make test` and the benches.
SERVE_STAMP := $(VENV)/.serve-stamp
TEST_STAMP  := $(VENV)/.test-stamp
HOST   ?= 127.0.0.1
PORT   ?= 8000
# pytest-xdist workers; CI machines here have 2 cores.
JOBS   ?= 2
# System requirements by name (scripts/setup.sh holds their apt packages); tests ask
# for them by these names, and tests/test_setup.py checks each is in TEST_NEEDS.
SERVE_NEEDS := egl
TEST_NEEDS  := egl chromium cxx python3 redis nginx setpriv ip

.PHONY: serve lecture test install bench bench-reliability golden clean

$(BIN)/python:
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 10) else "QuatLab needs Python >= 3.10")'
	@scripts/setup.sh venv
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(SERVE_STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e .
	@touch $@

$(TEST_STAMP): $(SERVE_STAMP)
	$(BIN)/python -m pip install -q -e '.[test]'
	@touch $@

install: $(SERVE_STAMP)

serve: $(SERVE_STAMP)
	@scripts/setup.sh $(SERVE_NEEDS)
	$(BIN)/quatlab serve --host $(HOST) --port $(PORT)

# A lecture: listen on this machine's network addresses and print them with QR codes
# (docs/presenting.md, "Serving a lecture"). `make serve` stays on 127.0.0.1.
lecture: $(SERVE_STAMP)
	@scripts/setup.sh egl
	$(BIN)/quatlab serve --lecture --port $(PORT)

test: $(TEST_STAMP)
	@scripts/setup.sh $(TEST_NEEDS)
	$(BIN)/python -m pytest -n $(JOBS) -q $(PYTEST_ARGS)

bench: $(TEST_STAMP)
	@scripts/setup.sh egl chromium
	$(BIN)/python bench/core.py
	$(BIN)/python bench/api.py
	$(BIN)/python bench/render.py
	$(BIN)/python bench/view.py
	$(BIN)/python bench/animator.py

# Load, soak, faults and scale-out (about 8 minutes; see docs/reliability.md).
bench-reliability: $(TEST_STAMP)
	@scripts/setup.sh egl
	$(BIN)/python bench/reliability.py

# Regenerate the golden images of the renderer tests (see tests/golden/README.md).
golden: $(TEST_STAMP)
	$(BIN)/python -m tests.golden.regenerate

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis
