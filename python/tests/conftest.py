"""Shared fixtures: the repository, the small trunk scenario, the CLI binary to compare with."""

import os
import pathlib
import subprocess

import pytest

import softreach

ROOT = pathlib.Path(__file__).resolve().parents[2]
TRUNK_SMALL = ROOT / "scenarios" / "trunk-small.toml"


def cli_path() -> pathlib.Path:
    """The `softreach` binary: $SOFTREACH_CLI (the Makefile sets it), else the release build in
    $CARGO_TARGET_DIR or target/."""
    if os.environ.get("SOFTREACH_CLI"):
        return pathlib.Path(os.environ["SOFTREACH_CLI"])
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "release" / "softreach"


@pytest.fixture(scope="session")
def cli():
    """Run the CLI: cli(*args) -> CompletedProcess (text, captured). Fails (does not skip)
    when the binary is missing: build it with `cargo build --release`."""
    exe = cli_path()
    if not exe.exists():
        pytest.fail(f"the softreach CLI is not built at {exe}: run `cargo build --release`")

    def run(*args, **kw):
        return subprocess.run(
            [str(exe), *map(str, args)], capture_output=True, text=True, cwd=ROOT, **kw
        )

    return run


@pytest.fixture(scope="session")
def trunk():
    return softreach.Scenario.load(TRUNK_SMALL)


@pytest.fixture(scope="session")
def small_boundary(trunk):
    """A tiny sweep (12 x 3 rays) shared by the shape tests."""
    return trunk.boundary(n_z=12, n_x=3, threads=2, progress=False)
