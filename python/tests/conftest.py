"""Shared fixtures: the repository's scenarios and the `avsim` command line to compare with.

The CLI binary is `$AVSIM_BIN`, else `target/release/avsim` of the repository (built by
`cargo test --release` / `cargo build --release`); a test that needs it fails without it (it
is part of what the suite checks, not optional).
"""

import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "scenarios"
FIXTURES = REPO / "tests" / "fixtures"


def avsim_bin() -> pathlib.Path:
    env = os.environ.get("AVSIM_BIN")
    path = pathlib.Path(env) if env else REPO / "target" / "release" / "avsim"
    if not path.is_file():
        pytest.fail(
            f"the avsim CLI is not at {path}: run `cargo build --release` in {REPO} "
            "or set AVSIM_BIN"
        )
    return path


@pytest.fixture
def cli():
    """Runs the avsim CLI; returns the CompletedProcess (text mode)."""

    def run(*args, check=True):
        p = subprocess.run(
            [str(avsim_bin()), *map(str, args)], capture_output=True, text=True, cwd=REPO
        )
        if check and p.returncode != 0:
            raise AssertionError(f"avsim {' '.join(map(str, args))} failed: {p.stderr}")
        return p

    return run
