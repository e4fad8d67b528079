"""Shared paths and helpers of the fe2dem Python tests.

The comparisons run the command-line binary built by
``cargo build --release -p fe2dem`` (or ``cargo test --workspace --release``)
at the repository root; ``FE2DEM_BIN`` names another one.
"""

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
CELL_A = REPO / "cases" / "cells" / "A_10MPa.pack"


@pytest.fixture(scope="session")
def cli():
    """The fe2dem binary; a missing binary fails (not skips) the tests that need it."""
    b = Path(os.environ.get("FE2DEM_BIN", REPO / "target" / "release" / "fe2dem"))
    if not b.is_file():
        pytest.fail(
            f"{b} not found: build it with `cargo build --release -p fe2dem` "
            "at the repository root (or set FE2DEM_BIN)"
        )

    def run(*args, cwd=None):
        p = subprocess.run(
            [str(b), *map(str, args)], cwd=cwd, capture_output=True, text=True
        )
        assert p.returncode == 0, f"fe2dem {' '.join(map(str, args))} failed:\n{p.stderr}"
        return p

    return run


def read_csv(path):
    """A numeric CSV as (header, rows of floats)."""
    lines = Path(path).read_text().splitlines()
    header = lines[0].split(",")
    rows = [[float(c) for c in l.split(",")] for l in lines[1:] if l.strip()]
    return header, rows


TINY_CASE = """name = "tiny"
description = "1x1 mesh of the type-A cell, {steps} load steps (Python tests)"
[specimen]
width = 0.05
height = 0.05
nx = 1
ny = 1
[loading]
kind = "biaxial"
confining_pressure = 10e6
strain_per_step = 1e-3
axial_strain = {strain}
[cell]
packing = "{packing}"
consolidate = false
[heterogeneity]
kind = "gaussian"
cv = 0.05
seed = 7
[output]
every = 1
checkpoint_every = 1
history_points = [[0.025, 0.025]]
"""


@pytest.fixture()
def tiny_case(tmp_path):
    """Writes a tiny case (1x1 Q8: 4 cells of 691 disks) with `steps` load steps."""

    def make(steps=2, name="tiny.toml"):
        p = tmp_path / name
        p.write_text(
            TINY_CASE.format(steps=steps, strain=steps * 1e-3, packing=CELL_A.as_posix())
        )
        return p

    return make
