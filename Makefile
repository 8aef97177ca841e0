# Two user-facing targets: `make demo` (closed-loop run, bag, metrics, plots)
# and `make test` (the whole suite). Each sets itself up on first use:
# .venv from the pinned requirements, then `colcon build` into install/.
# Later runs redo only what changed (make tracks the stamps below).

SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PACKAGES := nmr_msgs_util nmr_sim nmr_controllers
SOURCES := $(shell find $(PACKAGES) -type f -not -path '*/__pycache__/*' -not -path '*/test/*')
# Every command runs inside the venv and the colcon overlay, as in a real
# Jazzy workspace after `source install/setup.bash`.
RUN := source $(VENV)/bin/activate && source install/setup.bash &&

.PHONY: demo test bench reproduce soak tune-demo clean

demo: install/.built
	$(RUN) python -m nmr_sim.studies.demo $(ARGS)

test: install/.built
	$(RUN) python -m pytest $(PYTEST_ARGS)

reproduce: install/.built
	$(RUN) python -m nmr_sim.studies.reproduce $(ARGS)

bench: install/.built
	$(RUN) python bench/run_all.py $(ARGS)

# excite the harsh plant -> identify -> tune every law -> verify over DDS (issue 14's workflow)
tune-demo: install/.built
	$(RUN) python -m nmr_sim.studies.tune_demo $(ARGS)

soak: install/.built
	$(RUN) python bench/soak.py $(ARGS)

$(VENV)/.installed: requirements.txt requirements-bootstrap.txt
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --disable-pip-version-check -r requirements-bootstrap.txt
	$(VENV)/bin/pip install --quiet --disable-pip-version-check -r requirements.txt
	touch $@

install/.built: $(VENV)/.installed $(SOURCES)
	source $(VENV)/bin/activate && colcon --log-base log build \
		--base-paths $(PACKAGES) --build-base build --install-base install \
		--event-handlers console_cohesion- summary-
	touch $@

clean:
	rm -rf build install log
