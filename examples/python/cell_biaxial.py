"""A drained biaxial test of one cell at sigma3 = 10 MPa, plotted.

    python examples/python/cell_biaxial.py [AXIAL_STRAIN]

The same test as `fe2dem rve test biaxial --packing cases/cells/A_10MPa.pack
--sigma3 10e6 --axial-strain E --out DIR` (its curve.csv, number for number).
Writes cell_biaxial.png when matplotlib is installed, else prints the curve.
"""

import sys
from pathlib import Path

import fe2dem

REPO = Path(__file__).resolve().parents[2]
strain = float(sys.argv[1]) if len(sys.argv) > 1 else 0.01

cell = fe2dem.Cell.load(REPO / "cases" / "cells" / "A_10MPa.pack")
r = fe2dem.biaxial(cell, 10e6, axial_strain=strain)
k = r["c_star"]
print(f"{len(r['eps1'])} rows, {r['debonded'][-1]} bonds broken, C* at row {k}")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    for e, q, n in zip(r["eps1"], r["q"], r["porosity"]):
        print(f"{e:.5f}  q {q / 1e6:8.3f} MPa  porosity {n:.5f}")
    sys.exit(0)

fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.5))
a.plot(r["eps1"] * 100, r["q"] / 1e6)
a.set(xlabel="axial strain (%)", ylabel="q (MPa)", title="deviator")
b.plot(r["p"] / 1e6, r["porosity"][0] - r["porosity"])
b.set(xlabel="p (MPa)", ylabel="porosity reduction", title="compaction")
if k is not None:
    a.axvline(r["eps1"][k] * 100, ls="--", c="k")
    b.axvline(r["p"][k] / 1e6, ls="--", c="k")
fig.tight_layout()
fig.savefig("cell_biaxial.png", dpi=120)
print("wrote cell_biaxial.png")
