# make demo : set up .venv, build with colcon, run the SAUVIM demo
# make test : set up .venv, build with colcon, run the test suite
PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.requirements-installed
ENV := . scripts/ros_env.sh &&

.PHONY: setup build demo test colcon-test clean

$(STAMP): requirements.txt
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --upgrade 'pip>=23'
	$(VENV)/bin/pip install -r requirements.txt
	touch $(STAMP)

setup: $(STAMP)

build: setup
	. $(VENV)/bin/activate && colcon build --event-handlers console_direct- \
	    --packages-select sauvim_thrusters

demo: build
	$(ENV) sauvim_demo

test: build
	$(ENV) python -m pytest -q test

colcon-test: build
	$(ENV) colcon test --packages-select sauvim_thrusters --event-handlers console_direct- \
	    --return-code-on-test-failure && colcon test-result --verbose

clean:
	rm -rf build install log
