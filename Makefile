# QuatLab: `make serve` runs the app, `make test` runs the whole suite.
# Both create .venv if needed and install what is missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
HOST   ?= 127.0.0.1
PORT   ?= 8000
# pytest-xdist workers; CI machines here have 2 cores.
JOBS   ?= 2

.PHONY: serve test install bench bench-reliability golden clean

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 10) else "QuatLab needs Python >= 3.10")'
	@scripts/setup.sh venv
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	@touch $@

install: $(STAMP)

serve: $(STAMP)
	@scripts/setup.sh egl
	$(BIN)/quatlab serve --host $(HOST) --port $(PORT)

test: $(STAMP)
	@scripts/setup.sh egl chromium cxx redis
	$(BIN)/python -m pytest -n $(JOBS) -q $(PYTEST_ARGS)

bench: $(STAMP)
	@scripts/setup.sh egl chromium
	$(BIN)/python bench/core.py
	$(BIN)/python bench/api.py
	$(BIN)/python bench/render.py
	$(BIN)/python bench/view.py
	$(BIN)/python bench/animator.py

# Load, soak, faults and scale-out (about 8 minutes; see docs/reliability.md).
bench-reliability: $(STAMP)
	@scripts/setup.sh egl
	$(BIN)/python bench/reliability.py

# Regenerate the golden images of the renderer tests (see tests/golden/README.md).
golden: $(STAMP)
	$(BIN)/python -m tests.golden.regenerate

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis
