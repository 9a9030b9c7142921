# softreach: two commands set up a fresh Debian machine and run everything.
#   make demo   install what is missing, build, estimate the 3-tendon trunk's workspace
#               (864 rays, the default solver): pictures, surface, volume
#   make test   install what is missing, check formatting and lints, run every test
CARGO ?= cargo
OUT ?= out

.PHONY: deps build demo test bench doc clean-out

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
	$(CARGO) fmt --check
	$(CARGO) clippy --release --all-targets -- -D warnings
	$(CARGO) test --release
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --no-deps

bench: deps
	$(CARGO) bench --bench statics

clean-out:
	rm -rf $(OUT)
