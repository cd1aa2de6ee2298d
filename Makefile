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

# Serial by default.  TEST_WORKERS=2: two pytest-xdist workers, the ROS tests one after the
# other on one of them, each other test module whole on either (test/conftest.py); on a
# loaded machine it saved nothing and starved a realtime graph test (docs/benchmarks.md).
TEST_WORKERS ?= 0

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(PY) -m pytest $(if $(filter 0,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadgroup)

clean:
	rm -rf $(VENV) build install log
