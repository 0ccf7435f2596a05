# omni_relay_controller: `make demo` sets everything up and runs the main job;
# `make test` runs the whole test suite. Both are idempotent.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.omni-installed
OUT ?= out

.PHONY: setup setup-dev demo test test-other-cpu lint bench clean

# The package is installed as a wheel, not editable, so that its data files (ament
# index marker, package.xml, config/) land in .venv/share as in a colcon install; any
# change to its sources re-installs it.
SOURCES := $(shell find omni_relay_controller omni_sim_plant omni_msgs_config config resource \
	-type f -not -name '*.pyc' -not -name '_build_info.py' 2>/dev/null)
DEPS_STAMP := $(VENV)/.omni-deps
DEV_STAMP := $(VENV)/.omni-dev-deps
# uv installs the pinned wheels in parallel: a fresh set-up takes seconds instead of the
# minute and a half pip takes for the same pins (docs/guide/install.md).
UV_VERSION := 0.13.15
UV := $(BIN)/uv pip install --quiet --python $(BIN)/python

$(BIN)/uv:
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check uv==$(UV_VERSION)

$(DEPS_STAMP): requirements.txt constraints.txt | $(BIN)/uv
	$(UV) -r requirements.txt -c constraints.txt
	touch $(DEPS_STAMP)

$(DEV_STAMP): requirements-dev.txt requirements.txt constraints.txt | $(BIN)/uv
	$(UV) -r requirements-dev.txt -c constraints.txt
	touch $(DEV_STAMP)

setup: $(STAMP)
setup-dev: $(STAMP) $(DEV_STAMP)

$(STAMP): $(DEPS_STAMP) setup.py package.xml setup.cfg $(SOURCES)
	$(UV) --no-deps --no-build-isolation --reinstall .
	rm -rf build *.egg-info
	touch $(STAMP)

demo: setup
	$(BIN)/demo --out $(OUT)

test: setup-dev
	$(BIN)/python -m pytest -ra -n 3 --dist worksteal

# The suite as another x86-64 CPU runs it: glibc's libm without its AVX and FMA variants,
# numpy without the SIMD kernels it dispatches here, and numpy's sin, cos, exp, ... one ulp
# off this libm, as AVX-512 kernels may be (test/other_cpu; docs/reference/reproducibility.md).
test-other-cpu: setup-dev
	GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA,-AVX,-FMA4 \
	NPY_DISABLE_CPU_FEATURES="$$($(BIN)/python -c "import numpy; print(' '.join(numpy.show_config(mode='dicts')['SIMD Extensions'].get('found', [])))")" \
	PYTHONPATH="$(CURDIR)/test/other_cpu$${PYTHONPATH:+:$$PYTHONPATH}" \
	$(BIN)/python -m pytest -ra -n 3 --dist worksteal

lint: setup-dev
	$(BIN)/python -m flake8 omni_relay_controller omni_sim_plant omni_msgs_config test bench launch setup.py

bench: setup-dev
	$(BIN)/python bench/run_all.py

clean:
	rm -rf build install log $(OUT) .pytest_cache
