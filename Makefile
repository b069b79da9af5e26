# make demo : set up .venv, build with colcon, run the SAUVIM demo
# make test : set up .venv, build with colcon, run the test suite
PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.requirements-installed
ENV := . scripts/ros_env.sh &&
# Where colcon builds and installs (override to keep parallel work trees apart).
SAUVIM_BUILD ?= build
SAUVIM_INSTALL ?= install
export SAUVIM_INSTALL
export COLCON_LOG_PATH ?= log

.PHONY: setup build demo test colcon-test clean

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

test: build
	$(ENV) python -m pytest -q test

colcon-test: build
	$(ENV) colcon test --packages-select sauvim_thrusters --event-handlers console_direct- \
	    --build-base $(SAUVIM_BUILD) --install-base $(SAUVIM_INSTALL) \
	    --return-code-on-test-failure && colcon test-result --test-result-base $(SAUVIM_BUILD) --verbose

clean:
	rm -rf build install log
