"""Type stubs of the fe2dem module (the Rust extension in crates/python).

Units are SI; stresses are compression positive; x is lateral, y axial.
Every array returned is a new numpy array (a copy of the data at the time
of the call).
"""

from __future__ import annotations

import os
import pathlib
from typing import Any, Callable, Literal, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

#: The columns of ``curve.csv`` (lab tests), in order.
CURVE_COLUMNS: list[str]

_Path = Union[str, os.PathLike[str]]
_F64 = npt.NDArray[np.float64]

class InputError(ValueError):
    """Bad input (the CLI's exit status 2): the message names the file,
    line or key and the reason."""

class CaseError(InputError):
    """A case that does not validate."""

    key: Optional[str]
    """The key, with its table (``"specimen.nx"``), where one is named."""
    line: Optional[int]
    """1-based line in the case file; None for a case given as a dict."""

class Cell:
    """One periodic cell of bonded disks (the RVE at a Gauss point)."""

    @staticmethod
    def load(path: _Path, material: Optional[_Path] = None) -> Cell:
        """A ``.pack`` (``material`` overrides its settings) or a ``.xyr``
        packing text (with ``material``, default Table 1 values)."""
    @staticmethod
    def prepare(
        type: Literal["A", "B"] = "A",
        pressure: float = 10e6,
        seed: int = 1,
        *,
        calibrated: bool = False,
        material: Optional[_Path] = None,
        to_pressure: Optional[float] = None,
    ) -> Cell:
        """A dual-porosity cell by the recipe of ``type`` (``fe2dem rve prepare``)."""
    def save(self, path: _Path) -> None:
        """``.xyr`` (by extension) as packing text, else a native ``.pack``."""
    def copy(self) -> Cell: ...
    def __copy__(self) -> Cell: ...
    def __deepcopy__(self, memo: Any) -> Cell: ...
    def info(self) -> dict[str, Any]:
        """What ``fe2dem rve info --json`` prints."""
    def apply(self, grad_du: npt.ArrayLike, steps: Optional[int] = None) -> int:
        """Apply the 2×2 displacement-gradient increment over ``steps`` DEM
        steps (default from ``dem.steps_per_strain``); returns the steps."""
    def step(self, n: int = 1) -> None:
        """``n`` DEM steps with the current velocity gradient (zero after ``apply``)."""
    def stress(self) -> _F64:
        """Cauchy stress, 2×2, Pa, compression positive."""
    def tangent(
        self,
        kind: Literal["affine", "relaxed"] = "affine",
        sliding: Literal["free", "coulomb"] = "free",
    ) -> _F64:
        """4×4 tangent (index 2i+j), tension-positive stress rate."""
    @property
    def porosity(self) -> float: ...
    def fabric(self) -> dict[str, dict[str, Any]]:
        """``{"compressive": f, "tensile": f}``; f has count, phi (2×2),
        anisotropy, direction (rad)."""
    @property
    def breaks(self) -> dict[str, int]:
        """Bonds broken since cementation: tension, shear, total."""
    @property
    def unbalanced(self) -> float: ...
    @property
    def positions(self) -> _F64:
        """n×2 disk centres (m)."""
    @property
    def velocities(self) -> _F64:
        """n×2 fluctuating velocities (m/s)."""
    @property
    def radii(self) -> _F64: ...
    @property
    def angular_velocities(self) -> _F64: ...
    @property
    def rotations(self) -> _F64: ...
    @property
    def h(self) -> _F64:
        """The cell matrix (2×2, columns are the base vectors)."""
    @property
    def dt(self) -> float: ...
    @property
    def steps(self) -> int: ...
    def contacts(self, all_pairs: bool = False) -> dict[str, np.ndarray]:
        """i, j, k (n×2), state (0 open, 1 frictional, 2 bonded), fn, fs, kn, kt."""
    def __len__(self) -> int: ...

def isotropic(
    cell: Cell,
    p_max: float,
    *,
    increments: int = 50,
    tol_unbalanced: float = 1e-2,
    tol_stress: float = 1e-3,
    max_rate: float = 1.0,
    max_steps: int = 2_000_000,
    knee_offset: float = 0.005,
) -> dict[str, Any]:
    """``fe2dem rve test isotropic`` on ``cell``: the curve.csv columns as
    arrays, and ``p_star`` (Pa or None)."""

def biaxial(
    cell: Cell,
    sigma3: Optional[float] = None,
    *,
    axial_strain: float,
    rate: float = 1.0,
    lateral: Optional[Literal["servo", "stress", "fixed"]] = None,
    record_every: float = 1e-4,
    hydrostatic: Union[_Path, npt.ArrayLike, None] = None,
    threshold: float = 0.1,
    abs_threshold: float = 2e-4,
    rel_tol: float = 0.25,
    abs_tol: float = 5e-4,
    tol_unbalanced: float = 1e-3,
    max_rate: float = 1.0,
    consolidate: bool = True,
) -> dict[str, Any]:
    """``fe2dem rve test biaxial`` on ``cell``: the curve.csv columns as
    arrays, and ``c_star`` (row index or None), ``sigma3_error``, ``steps``."""

def envelope(
    cell: Cell,
    sigma3: npt.ArrayLike,
    *,
    axial_strain: float = 0.05,
    rate: float = 1.0,
    hydrostatic: Union[_Path, npt.ArrayLike, None] = None,
    reference_p_max: float = 40e6,
    rel_tol: float = 0.25,
    abs_tol: float = 5e-4,
    fit: Literal["auto", "linear", "bilinear"] = "auto",
    threshold: float = 0.1,
    abs_threshold: float = 2e-4,
    threads: Optional[int] = None,
) -> dict[str, Any]:
    """``fe2dem rve envelope`` on copies of ``cell`` (left as it is), no
    files written: a biaxial test at each ``sigma3`` (Pa, in parallel on
    ``threads``), C* against the hydrostatic reference (``hydrostatic``, a
    curve.csv path or n×2 (p, porosity) array starting at or below the
    lowest σ3; else one run to ``reference_p_max``), and the yield-line fit.

    Returns a dict:

    - ``sigma3``, ``p``, ``q``, ``eps1``, ``porosity_change``, ``debonded``:
      float64 arrays, one entry per σ3, the C* point (NaN where a test found
      none); the rows that are not NaN are ``envelope.csv``'s.
    - ``fit`` (``"linear"`` / ``"bilinear"``) and ``p_star`` (Pa); both None,
      with the reason in ``fit_error``, when there are too few C* points
      (where the command line fails).
    - ``linear``: ``(a, b)`` of q = a + b·p, or None; ``bilinear``:
      ``(a1, b1, a2, b2, p_meet)`` (low-p line, high-p line), or None.
    - ``tests``: one dict per σ3, as ``biaxial`` returns.
    - ``hydrostatic``: the reference, the curve.csv columns and ``p_star`` of
      the one run, or ``p`` and ``porosity`` of the one given.

    Bad arguments raise ``InputError`` (a ``ValueError``) naming the argument.
    """

class Case:
    """A validated case (what ``fe2dem run`` reads from a case file)."""

    def __init__(self, table: dict[str, Any], base_dir: Optional[_Path] = None) -> None: ...
    @staticmethod
    def from_toml(path: _Path) -> Case: ...
    @property
    def name(self) -> str: ...
    @property
    def steps(self) -> int: ...
    @property
    def source(self) -> str: ...
    def to_toml(self) -> str: ...

def run(
    case: Union[Case, _Path],
    out: Optional[_Path] = None,
    *,
    threads: Optional[int] = None,
    resume: bool = False,
    progress: Optional[Callable[[dict[str, Any]], Any]] = None,
    overwrite: bool = False,
    force: bool = False,
    stop_after: Optional[int] = None,
) -> Run:
    """``fe2dem run``: the same outputs in ``out`` (default ``runs/<name>``).
    Ctrl-C stops after the load step in progress, its checkpoint kept."""

class Run:
    """A run's output folder."""

    def __init__(self, out: _Path) -> None: ...
    @property
    def out(self) -> pathlib.Path: ...
    @property
    def wall_seconds(self) -> Optional[float]: ...
    def global_table(self) -> dict[str, np.ndarray]:
        """global.csv as a dict of arrays."""
    @property
    def global_(self) -> dict[str, np.ndarray]:
        """The same as ``global_table()``."""
    def fields(self, step: int) -> dict[str, np.ndarray]:
        """gauss/step_NNNN.csv: Gauss-point positions and fields."""
    def field_steps(self) -> list[int]: ...
    def history(self, gp: int) -> dict[str, np.ndarray]:
        """history/gp_G.csv."""
    def history_points(self) -> list[int]: ...
    def report(self) -> pathlib.Path:
        """Write figures and report.md; returns the path of report.md."""
