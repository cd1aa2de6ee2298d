# Two entry points for a fresh machine (see README.md):
#   make demo   install what is missing, then fly the main job
#   make test   install what is missing, then run ruff and the whole test suite
VENV ?= .venv
PYTHON ?= python3
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell cat setup.py pyproject.toml | cksum | cut -d' ' -f1)

.PHONY: demo test install clean

$(STAMP):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	rm -f $(VENV)/.installed-*
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/hovercraft demo

# Two pytest-xdist workers by default (TEST_WORKERS=0: serial): the ROS tests one after the
# other on one of them, the lockstep graph tests one after the other beside them, each other
# test module whole on either, the longest first (test/conftest.py); docs/benchmarks.md has
# the times.  PYTEST_ARGS: more pytest options, e.g. PYTEST_ARGS=--durations=20.
TEST_WORKERS ?= 2
PYTEST_ARGS ?=

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(PY) -m pytest $(if $(filter 0,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadgroup --no-loadscope-reorder) $(PYTEST_ARGS)

clean:
	rm -rf $(VENV) build install log
