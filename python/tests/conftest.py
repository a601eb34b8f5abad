"""Shared fixtures: the CLI binary (to compare against) and coarse, fast settings."""

import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]

# A coarse problem that solves in about a second (the default one takes several).
FAST = dict(steps=60, knots=9, path_rms=5e-3, rest="joints")
FAST_CLI = ["--steps", "60", "--knots", "9", "--path-rms-mm", "5", "--rest", "joints"]


@pytest.fixture(scope="session")
def cli():
    """A function running `flexslew ARGS...` and returning its stdout (the binary from
    FLEXSLEW_BIN, else the workspace's release build)."""
    exe = pathlib.Path(os.environ.get("FLEXSLEW_BIN", REPO / "target" / "release" / "flexslew"))
    if not exe.is_file():
        pytest.fail(f"the flexslew binary {exe} is missing: `cargo build --release` or set FLEXSLEW_BIN")

    def run(*args):
        p = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
        return p.stdout

    return run
