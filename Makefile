# softreach: two commands set up a fresh Debian machine and run everything.
#   make demo   install what is missing, build, estimate the 3-tendon trunk's workspace
#               (864 rays, the default solver): pictures, surface, volume
#   make test   install what is missing, check formatting, lints and rustdoc, and run the fast
#               tests: the library's unit tests, the test programs (tests/inputs,
#               tests/mechanics, tests/workspace, tests/kkt.rs) but for the tests marked long,
#               the doc tests and the Python package's pytest suite
#   make test-long  the tests marked `#[ignore = "long: ..."]` (`grep -rn '"long:' tests`),
#               on make test's build: the full-space solver on the 12078-dof default trunk, the
#               structured KKT solver against MUMPS, the 72 x 12 trunk-small certificate and
#               both solvers' certified boundaries, forward clouds against boundaries and
#               resumed forward runs, resumed sweeps, repeated gaps, mirror copies with the
#               full-space solver, shards and --jobs. .ci/run runs make test, then make test-long
#   make python build and install the Python package into a virtual environment under target/
CARGO ?= cargo
OUT ?= out
# The cargo target folder (shared by the CLI's and the Python extension's builds).
TARGET_DIR := $(or $(CARGO_TARGET_DIR),target)
# The interpreter the virtual environment is made from (CPython >= 3.9).
PYTHON ?= python3
VENV ?= $(TARGET_DIR)/venv
PY_TOOLS = "maturin>=1.9,<2" "numpy>=1.21" "pytest>=7" "matplotlib>=3.5"

.PHONY: deps build demo test test-long bench bench-long doc clean-out python python-test python-bench

deps:
	@bash scripts/install-deps.sh

build: deps
	$(CARGO) build --release

# `cargo run` finds the binary wherever CARGO_TARGET_DIR puts it.
DEMO = $(OUT)/trunk-3-tendons
demo: build
	@mkdir -p $(OUT)
	$(CARGO) run --release --quiet -- boundary scenarios/trunk-3-tendons.toml -o $(DEMO)
	@echo
	@echo "pictures   $(DEMO)/boundary.png, $(DEMO)/boundary.svg (three views and a 3D view)"
	@echo "3D viewer  $(DEMO)/boundary.html (open it in a browser; no server or network needed)"
	@echo "surface    $(DEMO)/boundary.stl, boundary.ply (MeshLab, Blender), boundary.vtp (ParaView)"
	@echo "volume     printed above; also in $(DEMO)/summary.json under \"surface\""

test: deps
	$(CARGO) fmt --all --check
	$(CARGO) clippy --release --workspace --all-targets -- -D warnings
	$(CARGO) test --release
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --release --no-deps
	$(MAKE) python-test

# The long tier: every ignored test but two that are not checks to run on their own (the
# Ipopt bridge's child-process helper and the ray-timing report).
test-long: deps
	$(CARGO) test --release -- --ignored --skip option_file_child --skip report_ray_timings

# A virtual environment with the build and test tools (from PyPI), made once.
$(VENV)/.tools:
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q $(PY_TOOLS)
	@touch $@

# `pip install ./python` into that environment, reusing the cargo target folder: only what
# changed is rebuilt. (Outside make, a plain `pip install ./python` does the same build.)
# (The backend runs the `maturin` program, so the environment's bin/ goes first on PATH.)
python: deps $(VENV)/.tools
	PATH="$(abspath $(VENV))/bin:$$PATH" $(VENV)/bin/pip install -q --no-build-isolation ./python

# The package's tests compare it with the CLI, so the CLI is built first.
python-test: python
	$(CARGO) build --release --bin softreach
	SOFTREACH_CLI=$(TARGET_DIR)/release/softreach $(VENV)/bin/python -m pytest -q python/tests

# Python's overhead over the CLI on a trunk-small boundary, and the import time.
python-bench: python
	$(CARGO) build --release --bin softreach
	$(VENV)/bin/python python/bench/bench_overhead.py --cli $(TARGET_DIR)/release/softreach

# The benchmark tables of docs/benchmarks.md, measured again and rewritten in place (each with
# its machine, date, command and commit): the quick set (about 10 minutes), or with the long
# one too (the soft trunk's 864-ray sweeps and three forward-cloud checks, about an hour more). BENCH=name,name runs
# those only (`scripts/bench.py --list` names them).
bench: build
	$(PYTHON) scripts/bench.py $(if $(BENCH),--only $(BENCH))

bench-long: build
	$(PYTHON) scripts/bench.py --long $(if $(BENCH),--only $(BENCH))

clean-out:
	rm -rf $(OUT)

# The README's picture (docs/img/): the demo's three views and 3D view, made again by
# `make demo` and shrunk to at most 1000 pixels wide by scripts/readme-image.py (standard
# library only).
README_IMG = docs/img/trunk-3-tendons-boundary.png
.PHONY: readme-image
readme-image: demo
	@mkdir -p $(dir $(README_IMG))
	$(PYTHON) scripts/readme-image.py $(DEMO)/boundary.png $(README_IMG)
