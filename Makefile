# bam: the two commands a user needs are `make demo` and `make test`; both set everything up.
PYTHON ?= python3.11
VENV   ?= .venv
PY     := $(VENV)/bin/python
LOOP   := tools/loopback-only
PKGS   := bam_msgs_py bam_control bam_driver bam_sim bam_virtual_env bam_session bam_experiments bam_bringup bam_description
# The ROS 2 command line (ros2 run/launch/param/topic/service), vendored: tools/ros2-tools/README.md
ROS2_TOOLS := $(sort $(wildcard tools/ros2-tools/*.whl))
STAMP  := $(VENV)/.bam-installed
PYTEST_ARGS ?=
# Second dependency profile: Ubuntu 24.04's numpy, scipy, matplotlib and PyYAML (the versions an
# apt ROS 2 Jazzy lab PC has), everything else as requirements.txt.
VENV_JAZZY  ?= .venv-jazzy
STAMP_JAZZY := $(VENV_JAZZY)/.bam-installed
PYTEST_JAZZY_ARGS ?= $(PYTEST_ARGS)
SETUP_PYS := $(foreach p,$(PKGS),src/$(p)/setup.py)

.PHONY: setup kernel test test-main unit demo lint bench docs docs-check clean setup-jazzy test-jazzy

# The unit stage runs on this many pytest-xdist workers (the VM has 2 cores).
UNIT_JOBS ?= 2
# The ROS and slow tests too, a test module per worker (the modules marked `long` handed out
# first, in the order test/conftest.py gives them): each test has its own ROS domain
# (test/support/ros_helpers.py: session_domain_id) and loopback ports.
INTEGRATION_JOBS ?= 2
XDIST_INTEGRATION := -n $(INTEGRATION_JOBS) --dist loadgroup --no-loadscope-reorder --durations=12
# What `make test` runs on Ubuntu 24.04's library versions (.venv-jazzy) and not a second time on
# requirements.txt's: besides the unit tests, the tests whose results depend on numpy, scipy,
# matplotlib and PyYAML (bags, analysis, figures, the brake measurement) and the lab-PC paths
# themselves (the colcon workspace, `ros2 run`, `ros2 launch`: the lab PC runs them on exactly
# these versions), and four graph modules whose nodes the lab PC runs on them too (the lockstep
# container, the CAN backend, recorded sessions, the fault drills): beside the lab-PC modules,
# which are one xdist group, they use the stage's second worker.
JAZZY_TESTS := test/experiments/test_bag_analysis.py test/experiments/test_bad_bags.py \
               test/experiments/test_figures.py test/can/test_config_consistency.py test/session \
               test/labpc test/infra/test_packaging.py \
               test/graph/test_lockstep_container.py test/graph/test_can_backend.py \
               test/graph/test_recorded_sessions.py test/safety/test_fault_drills.py

# $(call install_venv,VENV,REQUIREMENTS): that venv with those pins, the ROS 2 CLI wheels, and
# the packages of src/ in editable mode, built with the venv's setuptools (requirements.txt): a
# build environment per package costs minutes on a loaded CI machine.
define install_venv
	test -x $(1)/bin/python || $(PYTHON) -m venv $(1)
	touch $(1)/COLCON_IGNORE  # a colcon build of the workspace around this clone skips it
	$(1)/bin/python -m pip install --quiet --upgrade pip
	$(1)/bin/python -m pip install --quiet -r $(2)
	$(1)/bin/python -m pip install --quiet --no-deps $(ROS2_TOOLS)
	$(1)/bin/python -m pip install --quiet --no-deps --no-build-isolation $(foreach p,$(PKGS),-e src/$(p))
endef

setup: $(STAMP)

# The batch engine's kernel compiled into ~/.cache/bam/numba (or loaded from there): the first
# batch run after a law changed would wait ~1 min for it (bam_experiments.closed_loop_kernel).
kernel: $(STAMP)
	$(PY) -c "from bam_experiments.closed_loop_kernel import compile_kernel; \
	from bam_control.kernel import engine; \
	print('batch kernel ready in %.1f s' % compile_kernel() if engine() == 'numba' \
	else 'batch engine interpreted (no numba or BAM_ENGINE=python)')"

$(STAMP): requirements.txt $(ROS2_TOOLS) $(SETUP_PYS)
	$(call install_venv,$(VENV),requirements.txt)
	touch $@

# The whole suite, fast signal first: the unit tests (about a minute), then the ROS and slow
# tests, then the Ubuntu 24.04 profile (test-jazzy). With PYTEST_ARGS (a selection) only that
# selection, in .venv.
ifeq ($(strip $(PYTEST_ARGS)),)
test: test-main test-jazzy
else
test: $(STAMP)
	$(LOOP) $(PY) -m pytest $(PYTEST_ARGS)
endif

test-main: $(STAMP)
	$(LOOP) $(PY) -m pytest --unit -n $(UNIT_JOBS)
	$(LOOP) $(PY) -m pytest --integration $(XDIST_INTEGRATION) $(foreach t,$(JAZZY_TESTS),--ignore=$(t))

# The ROS-free in-process tests (no `ros` or `slow` marker), with rclpy made unimportable in the
# test process and its children: about 1 min on 2 cores (test/support/unit_run.py).
unit: $(STAMP)
	$(LOOP) $(PY) -m pytest --unit -n $(UNIT_JOBS) $(PYTEST_ARGS)

setup-jazzy: $(STAMP_JAZZY)

# requirements.txt with the pins of requirements-jazzy.txt put in place of its own, and without
# the packages it lists as "-name" (not on the lab PC).
$(VENV_JAZZY)/requirements.txt: requirements.txt requirements-jazzy.txt
	mkdir -p $(VENV_JAZZY)
	awk -F'==' 'NR == FNR { if ($$0 ~ /^[A-Za-z]/) pin[tolower($$1)] = $$0; \
	    if ($$0 ~ /^-[A-Za-z]/) drop[tolower(substr($$1, 2))] = 1; next } \
	  /^[A-Za-z]/ && (tolower($$1) in drop) { next } \
	  /^[A-Za-z]/ && (tolower($$1) in pin) { print pin[tolower($$1)]; next } { print }' \
	  requirements-jazzy.txt requirements.txt > $@

# Under a lock: .ci/run sets this venv up in the background while the fast stage runs; the
# jazzy stage of `make test` waits on the lock, then finds the stamp up to date.
ifeq ($(JAZZY_LOCKED),1)
$(STAMP_JAZZY): $(VENV_JAZZY)/requirements.txt $(ROS2_TOOLS) $(SETUP_PYS)
	$(call install_venv,$(VENV_JAZZY),$(VENV_JAZZY)/requirements.txt)
	touch $@
else
$(STAMP_JAZZY): $(VENV_JAZZY)/requirements.txt $(ROS2_TOOLS) $(SETUP_PYS)
	flock $(VENV_JAZZY)/.setup.lock $(MAKE) --no-print-directory JAZZY_LOCKED=1 $@
endif

test-jazzy: $(STAMP_JAZZY)
	BAM_REQUIREMENTS=requirements-jazzy.txt $(LOOP) $(VENV_JAZZY)/bin/python -m pytest --unit -n $(UNIT_JOBS) $(PYTEST_JAZZY_ARGS)
	BAM_REQUIREMENTS=requirements-jazzy.txt $(LOOP) $(VENV_JAZZY)/bin/python -m pytest --integration $(XDIST_INTEGRATION) $(JAZZY_TESTS) $(PYTEST_JAZZY_ARGS)

demo: $(STAMP)
	$(LOOP) $(VENV)/bin/bam demo

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy

bench: $(STAMP)
	for b in bench/*.py; do $(LOOP) $(PY) $$b || exit 1; done

# The README's measured numbers (tools/docs_numbers.py): `docs` re-runs the commands that measure
# them and rewrites docs/numbers.json, the README's blocks and docs/figures/sweep.*; `docs-check`
# re-runs them and names each stale block (exit 1). Slow, so not part of `test` (which checks
# that the README renders from docs/numbers.json). ONLY=reproduce,zwidth: those sources only.
ONLY ?=
docs: $(STAMP)
	$(LOOP) $(PY) tools/docs_numbers.py update $(if $(ONLY),--only $(ONLY))

docs-check: $(STAMP)
	$(LOOP) $(PY) tools/docs_numbers.py check $(if $(ONLY),--only $(ONLY))

clean:
	rm -rf $(VENV) $(VENV_JAZZY) build install log out .pytest_cache .ruff_cache .hypothesis
