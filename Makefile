# Two commands on a fresh Debian 12 machine (as root):
#   make sim    run the main simulated job and print its summary
#   make test   run every test (pytest drives the ROS/rostest ones too)
#   make test-fast  the tests without ROS and without the slow ones (markers ros, slow)
# Both set everything up themselves and are idempotent.
SHELL := /bin/bash
ROOT := $(CURDIR)
VENV := $(ROOT)/.venv
PY := $(VENV)/bin/python
WS := $(ROOT)/.ws
APT_PACKAGES := $(shell cat $(ROOT)/config/apt-packages.txt | grep -v '^\#')
SETUP := source $(WS)/devel/setup.bash

.PHONY: all setup apt venv ws sim test test-fast bench clean
all: test

setup: apt venv ws

apt:
	@missing=""; for p in $(APT_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "[setup] apt-get install:$$missing"; \
	  export DEBIAN_FRONTEND=noninteractive; \
	  apt-get update -qq && apt-get install -y -qq --no-install-recommends $$missing >/dev/null || exit 1; \
	fi

$(PY):
	/usr/bin/python3 -m venv --system-site-packages $(VENV)
	$(PY) -m pip install -q --upgrade "pip<27"

$(VENV)/.requirements.stamp: requirements.txt | $(PY)
	$(PY) -m pip install -q -r requirements.txt
	touch $@

venv: apt $(VENV)/.requirements.stamp

ws: apt
	@# The package folder in the workspace links each top-level entry of the repo
	@# (not .ws/.venv), so rosrun/roslaunch searches see every node exactly once.
	@[ ! -L $(WS)/src/etasl_ros_control ] || rm $(WS)/src/etasl_ros_control
	@mkdir -p $(WS)/src/etasl_ros_control
	@find $(WS)/src/etasl_ros_control -maxdepth 1 -type l ! -exec test -e {} \; -delete
	@# results/ too (tracked by its .keep): $(find etasl_ros_control)/results is then the repo's results/;
	@# a real folder left there by an older workspace's launch moves over first
	@mkdir -p $(ROOT)/results
	@if [ -d $(WS)/src/etasl_ros_control/results ] && [ ! -L $(WS)/src/etasl_ros_control/results ]; then \
	  cp -a $(WS)/src/etasl_ros_control/results/. $(ROOT)/results/ && rm -rf $(WS)/src/etasl_ros_control/results; fi
	@for f in $(ROOT)/*; do ln -sfn $$f $(WS)/src/etasl_ros_control/; done
	@cd $(WS) && flock $(WS)/.lock catkin_make -DCMAKE_BUILD_TYPE=Release -DPYTHON_EXECUTABLE=/usr/bin/python3 >$(WS)/catkin_make.log 2>&1 \
	  || { tail -40 $(WS)/catkin_make.log; exit 1; }

test: setup
	@$(SETUP) && cd $(ROOT) && $(PY) -m pytest test -p no:cacheprovider $(PYTEST_ARGS)

# the quick subset: no ROS master/launch (marker ros) and no slow test (marker slow); see pytest.ini
test-fast: setup
	@$(SETUP) && cd $(ROOT) && $(PY) -m pytest test -p no:cacheprovider -m "not ros and not slow" $(PYTEST_ARGS)

sim: setup
	@$(SETUP) && cd $(ROOT) && $(PY) scripts/run_sim $(SIM_ARGS)

bench: setup
	@$(SETUP) && cd $(ROOT) && for b in bench/*.py; do case $$b in bench/_*|bench/rt_neighbours.py) continue;; esac; echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf $(WS)
