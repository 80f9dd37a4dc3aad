# Two commands: `make demo` and `make test`. Each creates or updates .venv by itself.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
CHROMIUM := /usr/bin/chromium
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

.PHONY: demo test test-slow lint bench clean venv

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "error: $(PYTHON) not found; install Python 3.11 or run 'make PYTHON=python3 ...'"; exit 1; }
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	@touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/sporadic demo --out runs/demo

# The report tests render run reports in Debian's headless Chromium (CI runs as root).
$(CHROMIUM):
	@command -v apt-get >/dev/null 2>&1 || { echo "error: the tests need $(CHROMIUM); install Chromium"; exit 1; }
	DEBIAN_FRONTEND=noninteractive apt-get update -qq
	DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
	@test -x $(CHROMIUM) || { echo "error: apt-get installed no $(CHROMIUM)"; exit 1; }

test: $(STAMP) $(CHROMIUM)
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup -m "not slow" tests src/sporadic

test-slow: $(STAMP) $(CHROMIUM)
	$(BIN)/python -m pip install --quiet torch==2.13.0 -e ".[test,peers]"
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup -m slow tests

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks

clean:
	rm -rf $(VENV) runs .pytest_cache
