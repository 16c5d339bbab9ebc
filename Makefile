# Two commands set everything up: `make run` and `make test` (each creates .venv when needed).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
# What the main job needs (the server, the UI), and beside it what the suite and the benches need too.
RUN_STAMP := $(VENV)/.installed-run
STAMP := $(VENV)/.installed

.PHONY: run test bench shots lint clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

$(RUN_STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet -e .
	touch $(RUN_STAMP)

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP) $(RUN_STAMP)

## run: the main job: the server (API on 127.0.0.1:8000, viser UI on 127.0.0.1:8080, SQLite alex.db);
## installs what the server needs only (the test extras are make test's and make bench's)
run: $(RUN_STAMP)
	$(VENV)/bin/alex-server

## test: the whole suite (unit, property, simulation, browser, doctests), on WORKERS processes (pytest-xdist;
## the browser tests stay together on one); WORKERS=0 runs it in this one
WORKERS ?= 2
test: $(STAMP)
	$(PY) -m pytest -n $(WORKERS) --dist loadgroup

## bench: speed targets, measured as ratios in one run; devices on a broker; then ALEX beside standard imitators (about 25 minutes)
bench: $(STAMP)
	$(PY) bench/decision_cycle.py
	$(PY) bench/rover_speed.py
	$(PY) bench/server_load.py
	@# Capacity: 200 taught real-time worlds at their rate within 5%; REST tutors beside 100 (p99 target 100 ms).
	@# A world off its rate makes the bench exit 1: said, and the rest of the benches still run.
	-$(PY) bench/server_load.py --taught 200 --tolerance 0.05
	-$(PY) bench/server_load.py --taught 100 --tolerance 0.05
	$(PY) bench/server_faults.py
	$(PY) bench/ui_latency.py
	-$(PY) bench/ui_switch.py
	$(PY) bench/device_fleet.py
	$(PY) bench/imitation.py

## shots: the screenshot set in docs/shots/ (desktop, phone upright and sideways; needs Debian's chromium)
shots: $(STAMP)
	$(PY) scripts/shots.py

lint: $(STAMP)
	$(PY) -m ruff check alex sim app tests bench scripts

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis *.egg-info
