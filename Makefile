# Two commands do it all on a fresh machine:
#   make run    create .venv, install (with the sweep extra: Ray Tune, Optuna), check the
#               aircraft, train the climb agent (run E); the last line says how it compares
#               with docs/RESULTS.md
#   make test   run the test suite
VENV ?= .venv
PY := $(VENV)/bin/python
# A CPU build of torch where one is at hand (pip looks on this machine's disk first); set
# TORCH_SPEC=torch to take whatever pip picks, or install torch yourself beforehand.
TORCH_SPEC ?= torch>=2.3,<2.14

# make run trains into this folder (a new one each time unless given: make run RUN_E=runs/x)
ifndef RUN_E
RUN_E := runs/E-$(shell date +%Y%m%d-%H%M%S)
endif

.PHONY: setup run test lint clean

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -c "import torch" 2>/dev/null || $(PY) -m pip install "$(TORCH_SPEC)"
	$(PY) -m pip install -e ".[test,zoo,export,sweep]"
	touch $@

run: setup
	$(VENV)/bin/jsbsim-mxs generate --check
	$(VENV)/bin/jsbsim-mxs train --preset E --out $(RUN_E)
	$(PY) -m jsbsim_mxs.evaluation.standing $(RUN_E)

test: setup
	$(VENV)/bin/python -m pytest -q -n auto --durations=20

lint: setup
	$(VENV)/bin/ruff check jsbsim_mxs tools tests

clean:
	rm -rf $(VENV) build *.egg-info
