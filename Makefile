# softreach: two commands set up a fresh Debian machine and run everything.
#   make demo   install what is missing, build, solve the paper's 3-tendon trunk
#   make test   install what is missing, check formatting and lints, run every test
CARGO ?= cargo
OUT ?= out

.PHONY: deps build demo test bench doc clean-out

deps:
	@bash scripts/install-deps.sh

build: deps
	$(CARGO) build --release

demo: build
	@mkdir -p $(OUT)
	./target/release/softreach mesh scenarios/trunk-3-tendons.toml
	./target/release/softreach solve scenarios/trunk-3-tendons.toml --u 100,0,0 --vtu $(OUT)/trunk-3-tendons.vtu

test: deps
	$(CARGO) fmt --check
	$(CARGO) clippy --release --all-targets -- -D warnings
	$(CARGO) test --release
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --no-deps

bench: deps
	$(CARGO) bench --bench statics

clean-out:
	rm -rf $(OUT)
