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


def rust_e(v):
    """``v`` as Rust's ``{:.6e}`` prints it (``1.5e7``, not ``1.5e+07``)."""
    m, e = f"{v:.6e}".split("e")
    return f"{m}e{int(e)}"


ENVELOPE_SIGMA3 = [2e6, 10e6, 15e6]
ENVELOPE_DIRS = ["sigma3_2e6", "sigma3_1e7", "sigma3_1.5e7"]  # Rust's `{:e}`


def test_envelope_matches_rve_envelope(cli, tmp_path):
    out = tmp_path / "cli"
    p = cli("rve", "envelope", "--packing", CELL_A,
            "--sigma3", ",".join(f"{s:g}" for s in ENVELOPE_SIGMA3),
            "--axial-strain", "0.025", "--out", out)
    cell = fe2dem.Cell.load(CELL_A)
    steps = cell.steps
    r = fe2dem.envelope(cell, ENVELOPE_SIGMA3, axial_strain=0.025)
    assert cell.steps == steps, "the cell is left as it is"
    # envelope.csv: the tests with a C*, in the order of sigma3.
    header, rows = read_csv(out / "envelope.csv")
    assert header == ["sigma3", "p", "q", "eps1", "porosity_change", "debonded"]
    found = ~np.isnan(r["p"])
    assert np.array_equal(r["sigma3"], ENVELOPE_SIGMA3)
    assert 2 <= len(rows) == found.sum() < len(ENVELOPE_SIGMA3), "a NaN row is tested"
    for k, name in enumerate(header):
        want = np.array([row[k] for row in rows])
        assert np.array_equal(r[name][found], want), name
    # The per-test folders and the hydrostatic reference.
    assert len(r["tests"]) == len(ENVELOPE_SIGMA3)
    for d, t in zip(ENVELOPE_DIRS, r["tests"]):
        assert_same_curve(out / d / "curve.csv", t)
    assert_same_curve(out / "hydrostatic" / "curve.csv", r["hydrostatic"])
    # The fit: stdout's lines, as printed (7 significant digits).
    lines = p.stdout.splitlines()
    assert r["fit"] == "linear" and r["fit_error"] is None and r["bilinear"] is None
    a, b = r["linear"]
    ps = rust_e(r["p_star"])
    assert f"linear fit: q = {rust_e(a)} + {rust_e(b)} p, p-intercept {ps} Pa" in lines
    assert lines[-1] == f"P*: {ps}"
    # The same reference given as an array: the same tests, nothing rerun.
    h = r["hydrostatic"]
    r2 = fe2dem.envelope(cell, ENVELOPE_SIGMA3, axial_strain=0.025,
                         hydrostatic=np.column_stack([h["p"], h["porosity"]]))
    assert set(r2["hydrostatic"]) == {"p", "porosity"}
    for d, t in zip(ENVELOPE_DIRS, r2["tests"]):
        assert_same_curve(out / d / "curve.csv", t)
    assert r2["p_star"] == r["p_star"]


def test_envelope_bad_arguments_name_them():
    cell = fe2dem.Cell.load(CELL_A)
    with pytest.raises(fe2dem.InputError, match="sigma3 needs at least one"):
        fe2dem.envelope(cell, [])
    with pytest.raises(fe2dem.InputError, match="sigma3 must be a positive"):
        fe2dem.envelope(cell, [1e6, -1.0])
    with pytest.raises(ValueError, match="sigma3.*finite"):
        fe2dem.envelope(cell, [1e6, np.nan])
    with pytest.raises(fe2dem.InputError, match="fit must be `auto`"):
        fe2dem.envelope(cell, [1e6], fit="cubic")
    with pytest.raises(fe2dem.InputError, match="reference_p_max .* must be above"):
        fe2dem.envelope(cell, [10e6, 20e6], reference_p_max=5e6)
    with pytest.raises(fe2dem.InputError, match="axial_strain must be in"):
        fe2dem.envelope(cell, [1e6], axial_strain=1.5)
    with pytest.raises(fe2dem.InputError, match="rate must be"):
        fe2dem.envelope(cell, [1e6], rate=0.0)
    with pytest.raises(fe2dem.InputError, match="above sigma3"):
        fe2dem.envelope(cell, [1e6], hydrostatic=[[2e7, 0.4], [3e7, 0.39]])
    with pytest.raises(ValueError, match="threads"):
        fe2dem.envelope(cell, [1e6], threads=0)
    assert cell.steps == fe2dem.Cell.load(CELL_A).steps, "no test ran"
