# Quick start: `make demo`, `make test` (everything), `make check` (the fast tier, under 3 min). Each sets itself up on a fresh clone; a second run with
# nothing changed reinstalls and rebuilds nothing.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
MSGS_PREFIX := .build/msgs/install
MSGS_BUILD := .build/msgs/build
VENV_STAMP := $(VENV)/.swiftpro-requirements
EDITABLE_STAMP := $(VENV)/.swiftpro-editable
MSGS_STAMP := .build/msgs/.built
MSGS_SOURCES := $(wildcard swiftpro_msgs/CMakeLists.txt swiftpro_msgs/package.xml swiftpro_msgs/msg/*.msg swiftpro_msgs/srv/*.srv \
  tools/control_msgs_subset/CMakeLists.txt tools/control_msgs_subset/package.xml tools/control_msgs_subset/*/*)

# The emulated board (emulator/, for running the maker's firmware itself): built where simavr's
# headers are (Debian: simavr libsimavr-dev); its tests say so and skip elsewhere.
BOARD_LIB := .build/board/libswiftpro_board.so
SIMAVR_HEADER := $(wildcard /usr/include/simavr/sim_avr.h)

.PHONY: setup test check lint demo demo-tracker-free demo-camera benchmark clean

setup: $(EDITABLE_STAMP) $(MSGS_STAMP) $(if $(SIMAVR_HEADER),$(BOARD_LIB))

$(BOARD_LIB): emulator/swiftpro_board.c
	mkdir -p $(dir $@)
	$(CC) -O2 -Wall -Wextra -shared -fPIC -o $@ $< -lsimavr

$(VENV_STAMP): requirements.txt constraints.txt tools/patch_wheel_cmake.py
	@echo "setup: creating $(VENV) and installing the pinned requirements"
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt -c constraints.txt
	$(PY) tools/patch_wheel_cmake.py $(VENV)
	touch $@

$(EDITABLE_STAMP): $(VENV_STAMP) pyproject.toml
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@# Plain path entries for the two source roots: found by the ordinary path finder, so a tests/
	@# folder named like a package (tests/swiftpro_ros) can never shadow the real one.
	printf '%s\n%s\n' "$(CURDIR)/swiftpro_ros" "$(CURDIR)/calibration" \
	  > $$($(PY) -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/_swiftpro_ros_sources.pth
	touch $@

$(MSGS_STAMP): $(VENV_STAMP) $(MSGS_SOURCES) tools/build_msgs.sh
	tools/build_msgs.sh $(VENV) $(MSGS_PREFIX) $(MSGS_BUILD)
	touch $@

test: setup lint
	$(PY) -m pytest

# The fast tier: the linters, the type checker over the pure core, and the unit tests on both cores.
check: setup lint
	$(PY) -m pytest -m unit -n 2

lint: setup
	$(VENV)/bin/ruff check swiftpro_ros calibration tests benchmarks tools
	$(VENV)/bin/mypy

demo: setup
	$(VENV)/bin/swiftpro_demo

demo-tracker-free: setup
	$(VENV)/bin/swiftpro_demo_tracker_free

demo-camera: setup
	$(VENV)/bin/swiftpro_demo_camera

benchmark: setup
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) .build demo-output demo-tracker-free-output demo-camera-output
