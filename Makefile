# bam: the two commands a user needs are `make demo` and `make test`; both set everything up.
PYTHON ?= python3.11
VENV   ?= .venv
PY     := $(VENV)/bin/python
LOOP   := tools/loopback-only
PKGS   := bam_msgs_py bam_control bam_driver bam_virtual_env bam_experiments bam_bringup
# The ROS 2 command line (ros2 run/launch/param/topic/service), vendored: tools/ros2-tools/README.md
ROS2_TOOLS := $(sort $(wildcard tools/ros2-tools/*.whl))
STAMP  := $(VENV)/.bam-installed
PYTEST_ARGS ?=

.PHONY: setup test demo lint bench clean

setup: $(STAMP)

$(STAMP): requirements.txt $(ROS2_TOOLS) $(foreach p,$(PKGS),src/$(p)/setup.py)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	touch $(VENV)/COLCON_IGNORE  # a colcon build of the workspace around this clone skips it
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt
	$(PY) -m pip install --quiet --no-deps $(ROS2_TOOLS)
	$(PY) -m pip install --quiet --no-deps $(foreach p,$(PKGS),-e src/$(p))
	touch $@

test: $(STAMP)
	$(LOOP) $(PY) -m pytest $(PYTEST_ARGS)

demo: $(STAMP)
	$(LOOP) $(VENV)/bin/bam demo

lint: $(STAMP)
	$(VENV)/bin/ruff check .

bench: $(STAMP)
	for b in bench/*.py; do $(LOOP) $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) build install log out .pytest_cache .ruff_cache .hypothesis
