# The two commands of the README: `make demo` (the main job) and `make test`.
# Both set everything up on a fresh machine and reuse what already exists.
SHELL := /bin/bash
RUN := scripts/with_env.sh
PACKAGES := . pa10_active_set_ik_interfaces pa10_active_set_ik_demo
SOURCES := $(shell git ls-files -co --exclude-standard -- package.xml setup.py setup.cfg \
	pa10_active_set_ik resource config urdf launch pa10_active_set_ik_interfaces \
	pa10_active_set_ik_demo 2>/dev/null)

.PHONY: setup build test test-unit demo bench clean

setup: install/.built

.venv/.setup-complete: requirements/*.txt scripts/setup_env.sh
	scripts/setup_env.sh

# colcon stops descending at a package, so the nested interfaces package is named explicitly.
install/.built: .venv/.setup-complete $(SOURCES)
	$(RUN) colcon --log-base log build --paths $(PACKAGES) --event-handlers console_cohesion- \
		--cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE=$(CURDIR)/.venv/bin/python
	touch $@

build: install/.built

# Every tier (pytest.ini: test/unit, test/integration, test/lint and the demo's tests).
test: install/.built
	$(RUN) pytest -q

# The unit tier alone: the source tree and the venv, no colcon build and no ROS graph.
test-unit: .venv/.setup-complete
	.venv/bin/python -m pytest -q test/unit

# paper_demo is installed where `ros2 run pa10_active_set_ik_demo paper_demo` finds it.
demo: install/.built
	$(RUN) install/pa10_active_set_ik_demo/lib/pa10_active_set_ik_demo/paper_demo

bench: install/.built
	$(RUN) python benchmarks/run_all.py

clean:
	rm -rf build install log demo_output bench_output
