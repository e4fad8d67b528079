"""A loading path the command line cannot drive: a cell sheared with the
principal direction of the imposed strain rate turning by 90 degrees.

    python examples/python/rotating_stress.py [STEPS]

First 10 increments of pure shear along y build a deviator; then each
increment is a pure shear of amplitude 2e-4 whose compressive axis makes
the angle a with y, a turning from 0 to 90 degrees over STEPS increments.
The script prints the direction of the major principal stress against the
strain-rate direction, the deviator and the bonds broken, increment by
increment.
"""

import math
import sys
from pathlib import Path

import numpy as np

import fe2dem

REPO = Path(__file__).resolve().parents[2]
steps = int(sys.argv[1]) if len(sys.argv) > 1 else 30
cell = fe2dem.Cell.load(REPO / "cases" / "cells" / "A_10MPa.pack")
amp = 2e-4


def principal_angle(s):
    """Angle (deg, from y) of the major principal (compressive) stress."""
    return math.degrees(0.5 * math.atan2(2 * s[0, 1], s[1, 1] - s[0, 0]))


def shear(a):
    """Pure shear of amplitude amp, shortening along (sin a, cos a)."""
    n = np.array([math.sin(a), math.cos(a)])
    t = np.array([math.cos(a), -math.sin(a)])
    return amp * (np.outer(t, t) - np.outer(n, n))


for _ in range(10):
    cell.apply(shear(0.0))
    cell.step(200)
print(" step  strain-axis  stress-axis   q (MPa)  broken")
for k in range(steps + 1):
    a = math.radians(90.0 * k / steps)
    cell.apply(shear(a))
    cell.step(200)  # let the disks settle in the fixed cell
    s = cell.stress()
    ev = np.linalg.eigvalsh(s)
    print(f"{k:5d}  {math.degrees(a):10.1f}  {principal_angle(s):11.1f}  "
          f"{(ev[1] - ev[0]) / 1e6:8.3f}  {cell.breaks['total']:6d}")
