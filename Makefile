# The two commands of the README: `make demo` (the main job) and `make test`.
# Both set everything up on a fresh machine and reuse what already exists.
SHELL := /bin/bash
RUN := scripts/with_env.sh
PACKAGES := . pa10_active_set_ik_interfaces
SOURCES := $(shell git ls-files -co --exclude-standard -- package.xml setup.py setup.cfg \
	pa10_active_set_ik resource config urdf launch pa10_active_set_ik_interfaces 2>/dev/null)

.PHONY: setup build test demo bench clean

setup: install/.built

.venv/.setup-complete: requirements/*.txt scripts/setup_env.sh
	scripts/setup_env.sh

# colcon stops descending at a package, so the nested interfaces package is named explicitly.
install/.built: .venv/.setup-complete $(SOURCES)
	$(RUN) colcon --log-base log build --paths $(PACKAGES) --event-handlers console_cohesion- \
		--cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE=$(CURDIR)/.venv/bin/python
	touch $@

build: install/.built

test: install/.built
	$(RUN) pytest test -q -p no:cacheprovider

# paper_demo is installed where `ros2 run pa10_active_set_ik paper_demo` finds it.
demo: install/.built
	$(RUN) install/pa10_active_set_ik/lib/pa10_active_set_ik/paper_demo

bench: install/.built
	$(RUN) python benchmarks/run_all.py

clean:
	rm -rf build install log demo_output bench_output
