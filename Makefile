# Two commands do it all on a fresh machine:
#   make run    create .venv, install (with the sweep extra: Ray Tune, Optuna), check the
#               aircraft, train the climb agent (run E)
#   make test   run the test suite
VENV ?= .venv
PY := $(VENV)/bin/python
# A CPU build of torch where one is at hand (pip looks on this machine's disk first); set
# TORCH_SPEC=torch to take whatever pip picks, or install torch yourself beforehand.
TORCH_SPEC ?= torch>=2.3,<2.14

.PHONY: setup run test lint clean

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -c "import torch" 2>/dev/null || $(PY) -m pip install "$(TORCH_SPEC)"
	$(PY) -m pip install -e ".[test,zoo,export,sweep]"
	touch $@

run: setup
	$(VENV)/bin/jsbsim-mxs generate --check
	$(VENV)/bin/jsbsim-mxs train --preset E

test: setup
	$(VENV)/bin/python -m pytest -q

lint: setup
	$(VENV)/bin/ruff check jsbsim_mxs tools tests

clean:
	rm -rf $(VENV) build *.egg-info
