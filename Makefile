# adaptive_smc -- pip-only workflow. Every target bootstraps .venv first (idempotent, fast
# when nothing changed), so `make experiment` and `make test` each work on a fresh clone.
# The ROS-native workflow (colcon build / ros2 run / ros2 launch) is in docs/install.md.

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help

VENV    ?= .venv
VENV_ABS = $(abspath $(VENV))
PY       = $(VENV_ABS)/bin/python
FLIGHTS ?= 12
OUT     ?= results/
# Extra pytest arguments, e.g.  make test PYTEST_ARGS='-m "not slow" -x'
PYTEST_ARGS ?=
# pytest-xdist worker processes of make test, a test file per worker at a time (the longest
# files first); 2 (the default, what CI runs) halves the time; 3 is faster still but loads the
# two cores so that wall-clock tests race more often; 0 = one process
# (docs/design.md, "Test suite in worker processes").
TEST_WORKERS ?= 2

# Environment for everything that runs from the venv: only the venv's ROS (the PyPI wheels,
# whose ament index lives in the venv prefix), never a sourced /opt/ros underlay, whose
# PYTHONPATH / LD_LIBRARY_PATH / RMW choice would not match the wheels.
VENV_ENV = env -u PYTHONPATH -u LD_LIBRARY_PATH -u RMW_IMPLEMENTATION \
	-u _ROS_WHEELS_BOOTSTRAP_COMPLETE -u ROS_STATIC_PEERS \
	AMENT_PREFIX_PATH=$(VENV_ABS) PATH=$(VENV_ABS)/bin:$$PATH

.PHONY: help bootstrap experiment results compare test sitl-test lint bench clean distclean

help:
	@echo "make experiment   run the paper's experiment: $(FLIGHTS) flights per case -> $(OUT)"
	@echo "make results      both formulations + controller comparison -> docs/results.md, docs/figures/"
	@echo "make compare      controller comparison only ($(FLIGHTS) flights per cell) -> docs/results.md"
	@echo "make test         ruff check + the whole pytest suite"
	@echo "make sitl-test    opt-in: fly real SITL binaries named by ARDUPILOT_SITL / PX4_SITL"
	@echo "make lint         ruff check only"
	@echo "make bench        run every benchmarks/*.py"
	@echo "make bootstrap    create/refresh $(VENV) (done by every target above)"
	@echo "make clean        remove caches and build leftovers (keeps $(VENV) and results/)"
	@echo "make distclean    clean + remove $(VENV) and results/"

bootstrap:
	@VENV=$(VENV_ABS) bash scripts/bootstrap.sh

experiment: bootstrap
	@echo "make experiment: .venv/bin/adaptive-smc experiment --flights $(FLIGHTS) --out $(OUT)"
	@$(VENV_ENV) $(VENV_ABS)/bin/adaptive-smc experiment --flights $(FLIGHTS) --out $(OUT)

results: bootstrap
	@$(VENV_ENV) $(PY) scripts/make_results.py --flights $(FLIGHTS)

compare: bootstrap
	@$(VENV_ENV) $(PY) scripts/make_results.py --part compare --flights $(FLIGHTS)

# ROS_DOMAIN_ID is derived from the recipe shell's pid (1..100) and discovery is kept on
# this host, so two test runs at once (or a real robot on the LAN) never see each other; the
# test harness gives each xdist worker a domain of its own (test/ros_harness.py).
# pytest's exit code 5 ("no tests collected") is a failure here: the suite has tests.
test: bootstrap
	@domain=$$(( $$$$ % 100 + 1 )); \
	echo "make test: ruff check"; \
	lint_rc=0; $(VENV_ENV) ruff check . || lint_rc=$$?; \
	echo "make test: compiling the kernels (adaptive-smc compile; seconds, cached)"; \
	$(VENV_ENV) $(VENV_ABS)/bin/adaptive-smc compile || exit 1; \
	echo "make test: pytest (ROS_DOMAIN_ID=$$domain, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)"; \
	test_rc=0; $(VENV_ENV) ROS_DOMAIN_ID=$$domain ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
		$(PY) -m pytest -n $(TEST_WORKERS) --dist loadfile $(PYTEST_ARGS) || test_rc=$$?; \
	if [ $$test_rc -eq 5 ]; then echo "make test: pytest collected no tests -- failing" >&2; fi; \
	if [ $$lint_rc -ne 0 ]; then echo "make test: ruff check failed" >&2; fi; \
	[ $$lint_rc -eq 0 ] && [ $$test_rc -eq 0 ]

# Opt-in tier: real ArduCopter / PX4 SITL binaries (docs/mavlink.md, "Real SITL"). Each test
# says what it skipped when ARDUPILOT_SITL / PX4_SITL is unset.
sitl-test: bootstrap
	@domain=$$(( $$$$ % 100 + 1 )); \
	echo "make sitl-test: ARDUPILOT_SITL=$${ARDUPILOT_SITL:-<unset>} PX4_SITL=$${PX4_SITL:-<unset>}"; \
	$(VENV_ENV) ROS_DOMAIN_ID=$$domain ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
		$(PY) -m pytest -m sitl -rs test/test_sitl.py $(PYTEST_ARGS)

lint: bootstrap
	@$(VENV_ENV) ruff check .

bench: bootstrap
	@shopt -s nullglob; files=(benchmarks/*.py); rc=0; \
	if [ $${#files[@]} -eq 0 ]; then echo "make bench: no benchmarks/*.py yet"; fi; \
	for f in "$${files[@]}"; do \
		echo "== $$f"; $(VENV_ENV) $(PY) "$$f" || rc=1; \
	done; \
	exit $$rc

clean:
	rm -rf build install log .pytest_cache .ruff_cache .hypothesis ./*.egg-info .bootstrap.lock
	find . \( -path ./.git -o -path ./$(VENV) \) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV) results
