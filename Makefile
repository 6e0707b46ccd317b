# foilcosim: FMI co-simulation component set for FSHC longitudinal control.
# `make compare` runs the main job, `make test` the test suite; both bootstrap .venv.

PYTHON ?= python3
VENV   := .venv
VPY    := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp

.PHONY: venv fmus ssp compare test lint bench clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --quiet --upgrade pip
	$(VPY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

fmus: venv
	$(VPY) -m foilcosim.fmubuild --dest fmus

ssp: fmus
	$(VPY) -m foilcosim.cli ssp

compare: ssp
	$(VPY) -m foilcosim.cli compare

test: fmus
	$(VPY) -m pytest -n 2 --dist loadfile

lint: venv
	$(VENV)/bin/ruff check components harness tests bench

bench: venv
	$(VPY) bench/fractional.py
	$(VPY) bench/fmi_overhead.py
	$(VPY) bench/closed_loop_table.py
	$(VPY) bench/plant_facts.py

clean:
	rm -rf fmus/*.fmu ssp/build results .pytest_cache
