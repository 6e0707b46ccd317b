# foilcosim: FMI co-simulation component set for FSHC longitudinal control.
# `make compare` runs the main job, `make test` the test suite; both bootstrap .venv.

PYTHON ?= python3
VENV   := .venv
VPY    := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
DEV    := $(VENV)/.dev-stamp

.PHONY: venv dev fmus ssp dist compare campaigns test lint bench clean

# venv: what the main job needs (the package and its dependencies); dev: plus the test and lint
# tools and the third-party engines of the cross-engine tests (pyproject.toml [dev]).
venv: $(STAMP)

dev: $(DEV)

$(STAMP): pyproject.toml
	test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --quiet --upgrade pip
	$(VPY) -m pip install --quiet -e .
	$(VPY) -m foilcosim.nativebuild
	touch $(STAMP)

$(DEV): $(STAMP)
	$(VPY) -m pip install --quiet -e '.[dev]'
	touch $(DEV)

fmus: venv
	$(VPY) -m foilcosim.fmubuild --dest fmus

ssp: fmus
	$(VPY) -m foilcosim.cli ssp

# dist/: the FMUs, the SSP archives, SHA256SUMS and a README for tool users (generated from the
# FMUs), packed as dist/foilcosim-<version>.tar.gz (foilcosim.dist).
dist: ssp
	$(VPY) -m foilcosim.dist --dest dist

compare: ssp
	$(VPY) -m foilcosim.cli compare

# The ablation ladder (paper, physical, physical-unfiltered) and the robustness map with the
# StateEstimator matched to the sensor and unfiltered, on the local pool of 2 workers
# (results/campaigns/<name>/, with figures and summary.md; --resume: only the missing cases
# run), then results/report.md again.
campaigns: fmus
	$(VPY) -m foilcosim.cli campaign examples/campaign_ablation.toml --resume --workers 2
	$(VPY) -m foilcosim.cli campaign examples/campaign_robustness.toml --resume --workers 2
	$(VPY) -m foilcosim.cli campaign examples/campaign_robustness_unfiltered.toml --resume \
		--workers 2
	$(VPY) -m foilcosim.cli report

test: dev fmus
	$(VPY) -m pytest -n 2 --dist loadfile

lint: dev
	$(VENV)/bin/ruff check components harness tests bench

bench: dev
	$(VPY) bench/fractional.py
	$(VPY) bench/fmi_overhead.py
	$(VPY) bench/closed_loop_table.py
	$(VPY) bench/plant_facts.py
	$(VPY) bench/hot_path.py
	$(VPY) bench/controller_variants.py
	$(VPY) bench/master_vs_libcosim.py
	$(VPY) bench/campaign_throughput.py
	$(VPY) bench/peak_rss.py

clean:
	rm -rf fmus/*.fmu ssp/build results dist .pytest_cache
