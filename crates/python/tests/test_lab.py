"""Lab tests from Python against `fe2dem rve test`: the same code on the same
cell with the same options must give the same numbers, so the curves are
compared exactly (bit for bit), not within a tolerance; any difference in
an option's default or in the cell's handling shows up as a mismatch."""

import numpy as np
import pytest

import fe2dem
from conftest import CELL_A, read_csv


def assert_same_curve(curve_csv, result):
    header, rows = read_csv(curve_csv)
    assert header == fe2dem.CURVE_COLUMNS
    assert len(rows) == len(result["eps1"]) > 2
    for k, name in enumerate(header):
        want = np.array([r[k] for r in rows])
        got = np.asarray(result[name], dtype=np.float64)
        bad = np.flatnonzero(want != got)
        assert bad.size == 0, (
            f"column {name}: {bad.size} rows differ, first row {bad[0]}: "
            f"CLI {want[bad[0]]!r}, Python {got[bad[0]]!r}"
        )


def test_biaxial_matches_rve_test_biaxial(cli, tmp_path):
    out = tmp_path / "cli"
    cli("rve", "test", "biaxial", "--packing", CELL_A, "--sigma3", "10e6",
        "--axial-strain", "3e-3", "--out", out)
    cell = fe2dem.Cell.load(CELL_A)
    r = fe2dem.biaxial(cell, 10e6, axial_strain=3e-3)
    assert_same_curve(out / "curve.csv", r)
    assert r["eps1"][-1] >= 3e-3
    assert r["debonded"].dtype == np.int64
    assert r["steps"] > 0 and r["sigma3_error"] < 1e-2


def test_biaxial_fixed_lateral_matches(cli, tmp_path):
    out = tmp_path / "cli"
    cli("rve", "test", "biaxial", "--packing", CELL_A, "--lateral", "fixed",
        "--axial-strain", "2e-3", "--record-every", "5e-4", "--out", out)
    r = fe2dem.biaxial(fe2dem.Cell.load(CELL_A), lateral="fixed",
                       axial_strain=2e-3, record_every=5e-4)
    assert_same_curve(out / "curve.csv", r)


def test_isotropic_matches_rve_test_isotropic(cli, tmp_path):
    out = tmp_path / "cli"
    cli("rve", "test", "isotropic", "--packing", CELL_A, "--p-max", "12e6",
        "--increments", "4", "--out", out)
    r = fe2dem.isotropic(fe2dem.Cell.load(CELL_A), 12e6, increments=4)
    assert_same_curve(out / "curve.csv", r)
    assert "p_star" in r


def test_bad_options_name_the_argument():
    cell = fe2dem.Cell.load(CELL_A)
    with pytest.raises(fe2dem.InputError, match="axial_strain must be in"):
        fe2dem.biaxial(cell, 10e6, axial_strain=2.0)
    with pytest.raises(fe2dem.InputError, match="sigma3 is required"):
        fe2dem.biaxial(cell, axial_strain=1e-3)
    with pytest.raises(fe2dem.InputError, match="sigma3 must be a positive"):
        fe2dem.biaxial(cell, float("nan"), axial_strain=1e-3)
    with pytest.raises(fe2dem.InputError, match="lateral must be"):
        fe2dem.biaxial(cell, 10e6, axial_strain=1e-3, lateral="x")
    with pytest.raises(ValueError, match="hydrostatic.*shape"):
        fe2dem.biaxial(cell, 10e6, axial_strain=1e-3, hydrostatic=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="hydrostatic.*finite"):
        fe2dem.biaxial(cell, 10e6, axial_strain=1e-3,
                       hydrostatic=[[1e7, 0.4], [np.nan, 0.39]])
    with pytest.raises(fe2dem.InputError, match="above sigma3"):
        fe2dem.biaxial(cell, 10e6, axial_strain=1e-3,
                       hydrostatic=[[2e7, 0.4], [3e7, 0.39]])
    with pytest.raises(fe2dem.InputError, match="p_max must be a positive"):
        fe2dem.isotropic(cell, -1.0)
    with pytest.raises(fe2dem.InputError, match="increments must be at least 1"):
        fe2dem.isotropic(cell, 12e6, increments=0)
    assert cell.steps == fe2dem.Cell.load(CELL_A).steps, "no test ran"
