# Two entry points: `make demo` and `make test`. Each creates .venv with the
# pinned dependencies on first use. The suite runs on two processes
# (pytest-xdist, one file per process at a time), then the headless-Chromium
# tests alone: Chromium renders in software and, beside a busy second
# process, one screenshot took 160 s instead of 6.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test docs lint bench figures clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev,ray,robots,docs]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/drake-tactile demo

test: $(STAMP)
	$(BIN)/ruff check .
	OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest -q -n 2 --dist loadfile --no-loadscope-reorder -m "not browser"
	OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest -q -m browser

# The API reference from the docstrings, into out/api (open out/api/index.html).
# Every warning is an error, so a broken docstring or import fails the build.
docs: $(STAMP)
	$(BIN)/python -W error -m pdoc drake_tactile --docformat restructuredtext \
		--output-directory out/api

# The README's pictures, from real runs: the flagship's surface.png and its
# U / Hausdorff plots, and the Fig. 3e/f comparison on the box.
figures: $(STAMP)
	OPENBLAS_NUM_THREADS=1 $(BIN)/drake-tactile explore --scenario pr2_bowl_greedy \
		--no-meshcat --quiet --out out/figures/pr2_bowl_greedy
	OPENBLAS_NUM_THREADS=1 $(BIN)/drake-tactile compare --object box --out out/figures/compare
	mkdir -p docs/figures
	cp out/figures/pr2_bowl_greedy/surface.png docs/figures/flagship_surface.png
	cp out/figures/pr2_bowl_greedy/uncertainty.png docs/figures/flagship_uncertainty.png
	cp out/figures/pr2_bowl_greedy/hausdorff.png docs/figures/flagship_hausdorff.png
	cp out/figures/compare/compare_uncertainty.png docs/figures/compare_uncertainty.png
	cp out/figures/compare/compare_hausdorff.png docs/figures/compare_hausdorff.png

bench: $(STAMP)
	OPENBLAS_NUM_THREADS=1 $(BIN)/python benchmarks/gp_update.py

clean:
	rm -rf $(VENV) build *.egg-info
