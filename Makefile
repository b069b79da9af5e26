# make demo : set up .venv, build with colcon, run the SAUVIM demo
# make test : set up .venv, build with colcon, run the test suite
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.requirements-installed
ENV := . scripts/ros_env.sh &&
# Where colcon builds and installs (override to keep parallel work trees apart).
SAUVIM_BUILD ?= build
SAUVIM_INSTALL ?= install
export SAUVIM_INSTALL
export COLCON_LOG_PATH ?= log

.PHONY: setup build demo test pytest clean

$(STAMP): requirements.txt
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --upgrade 'pip>=23'
	$(VENV)/bin/pip install -r requirements.txt
	touch $(STAMP)

setup: $(STAMP)

build: setup
	. $(VENV)/bin/activate && colcon build --event-handlers console_direct- \
	    --build-base $(SAUVIM_BUILD) --install-base $(SAUVIM_INSTALL) \
	    --packages-select sauvim_thrusters

demo: build
	$(ENV) sauvim_demo

# The suite runs through colcon test (the ROS-install path, so it cannot rot); pytest's own
# report is shown with the reason of every skip (-rs), then colcon's count and a closing line
# from the JUnit file that says why tests were skipped. The output is shown as it comes
# (console_direct+), so colcon's replay of stderr at the end is off (console_stderr-):
# colcon's pytest plugin writes the warnings summary to stderr, which would show it twice.
# Two pytest processes (-n 2): the topic-level tests mostly wait on the nodes, so two take
# 6 minutes where one takes 10 on 2 cores; each has a ROS domain of its own (conftest.py).
PYTEST_ARGS := -q -rs -p no:cacheprovider -n 2
test: build
	$(ENV) colcon test --packages-select sauvim_thrusters \
	    --event-handlers console_direct+ console_stderr- \
	    --build-base $(SAUVIM_BUILD) --install-base $(SAUVIM_INSTALL) \
	    --pytest-args $(PYTEST_ARGS); \
	colcon test-result --test-result-base $(SAUVIM_BUILD); \
	python scripts/test_summary.py $(SAUVIM_BUILD)

# Plain pytest against the same install (quicker while developing).
pytest: build
	$(ENV) python -m pytest $(PYTEST_ARGS) test

clean:
	rm -rf build install log
