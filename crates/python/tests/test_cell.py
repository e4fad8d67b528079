"""fe2dem.Cell: loading, saving, deforming and measuring one cell, and the
checks on what is passed in (shapes, dtypes, NaN)."""

import numpy as np
import pytest

import fe2dem
from conftest import CELL_A


@pytest.fixture()
def cell():
    return fe2dem.Cell.load(CELL_A)


def test_load_info_and_arrays(cell):
    info = cell.info()
    n = info["particles"]
    assert len(cell) == n > 0
    assert cell.positions.shape == (n, 2) and cell.positions.dtype == np.float64
    assert cell.velocities.shape == (n, 2)
    assert cell.radii.shape == (n,) and (cell.radii > 0).all()
    c = cell.contacts()
    assert len(c["i"]) == info["contacts"]
    assert c["k"].shape == (len(c["i"]), 2)
    assert ((c["state"] == 1) | (c["state"] == 2)).all()
    assert (c["state"] == 2).sum() == info["bonds"]
    assert len(cell.contacts(all_pairs=True)["i"]) >= len(c["i"])
    # Stress: the info's, symmetric, compression positive near 10 MPa.
    s = cell.stress()
    assert np.array_equal(s, np.array(info["stress"]))
    assert s[0, 1] == s[1, 0]
    assert 5e6 < 0.5 * np.trace(s) < 15e6
    assert cell.porosity == info["porosity"]
    f = cell.fabric()
    assert f["compressive"]["phi"].shape == (2, 2)
    assert abs(np.trace(f["compressive"]["phi"]) - 1.0) < 1e-12


def test_arrays_are_copies(cell):
    x = cell.positions
    x[:] = 0.0
    assert not np.array_equal(cell.positions, x)


def test_apply_step_and_tangents(cell):
    s0 = cell.stress()
    steps0 = cell.steps
    # 1e-4 axial shortening: n = max(floor(1e5 * 1e-4), 2) = 10 DEM steps.
    n = cell.apply([[0.0, 0.0], [0.0, -1e-4]])
    assert n == 10 and cell.steps == steps0 + 10
    cell.step(5)
    assert cell.steps == steps0 + 15
    assert cell.stress()[1, 1] > s0[1, 1], "axial shortening raises sigma_yy"
    assert cell.apply(np.zeros((2, 2)), steps=3) == 3
    a = cell.tangent("affine")
    r = cell.tangent("relaxed")
    assert a.shape == r.shape == (4, 4)
    # The affine tangent is the upper bound: relaxing the disks' fluctuations
    # can only soften the axial stiffness D_yyyy (index 2*1+1 = 3).
    assert 0 < r[3, 3] < a[3, 3]


def test_save_and_load_round_trip(cell, tmp_path):
    p = tmp_path / "c.pack"
    cell.save(p)
    back = fe2dem.Cell.load(p)
    assert np.array_equal(back.positions, cell.positions)
    assert np.array_equal(back.stress(), cell.stress())
    x = tmp_path / "c.xyr"
    cell.save(x)
    text = x.read_text()
    assert text.startswith("# fe2dem packing text v1")
    # A .xyr holds the geometry and contacts, not the material (read back
    # with Table 1 defaults), so only the positions are compared.
    back = fe2dem.Cell.load(x)
    assert np.array_equal(back.positions, cell.positions)


def test_copy_is_independent(cell):
    c2 = cell.copy()
    c2.apply([[0.0, 0.0], [0.0, -1e-4]])
    assert c2.steps != cell.steps


@pytest.mark.parametrize(
    "bad, words",
    [
        ([1.0, 2.0, 3.0], "shape"),
        (np.zeros((2, 3)), "shape"),
        (np.zeros((2, 2), dtype=complex), "dtype"),
        (np.array([["a", "b"], ["c", "d"]]), "dtype"),
        (np.array([[True, False], [False, True]]), "dtype"),
        ([[0.0, np.nan], [0.0, 0.0]], "finite"),
        ([[0.0, 0.0], [np.inf, 0.0]], "finite"),
        ("abc", "dtype"),
    ],
)
def test_bad_grad_du_is_a_value_error_naming_it(cell, bad, words):
    steps = cell.steps
    with pytest.raises(ValueError, match="grad_du") as e:
        cell.apply(bad)
    assert words in str(e.value)
    assert cell.steps == steps, "nothing ran"


def test_bad_keywords(cell):
    with pytest.raises(ValueError, match="steps"):
        cell.apply(np.zeros((2, 2)), steps=0)
    with pytest.raises(ValueError, match="kind"):
        cell.tangent("secant")
    with pytest.raises(ValueError, match="sliding"):
        cell.tangent("relaxed", sliding="x")
    with pytest.raises(ValueError, match="type"):
        fe2dem.Cell.prepare(type="C")
    with pytest.raises(ValueError, match="pressure"):
        fe2dem.Cell.prepare(pressure=float("nan"))


def test_bad_files_name_the_file(tmp_path):
    missing = tmp_path / "none.pack"
    with pytest.raises(fe2dem.InputError, match="none.pack"):
        fe2dem.Cell.load(missing)
    junk = tmp_path / "junk.pack"
    junk.write_bytes(b"not a packing")
    with pytest.raises(ValueError, match="junk.pack"):
        fe2dem.Cell.load(junk)
    bad = tmp_path / "bad.xyr"
    bad.write_text("# fe2dem packing text v1\ncell 1 0 0 1\nthickness 1\n0.5 0.5 oops\n")
    with pytest.raises(ValueError, match=r"bad.xyr:4"):
        fe2dem.Cell.load(bad)
