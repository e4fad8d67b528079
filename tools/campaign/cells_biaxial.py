#!/usr/bin/env python3
"""Single-cell drained biaxial tests of the shipped and the calibrated type-A
cells (and YADE's own cell at 10 MPa), with C* against each cell set's own
isotropic curve (docs/validation.md, "Which cells"):

    python3 tools/campaign/cells_biaxial.py OUT_DIR [FE2DEM]

Each test: `fe2dem rve test biaxial --sigma3 S --axial-strain 0.04 --rate 10`
(0.1 % per 100 DEM steps, the coupled runs' rate), a second or two each.
Prints one Markdown table row per cell: C* (p, q, eps1), the largest q and
where, and q at 1-4 %.
"""
import csv
import os
import subprocess
import sys

OUT = sys.argv[1]
F = sys.argv[2] if len(sys.argv) > 2 else "target/release/fe2dem"
C = "cases/cells"
Y = "crates/dem/tests/data/yade-rve-A"
os.makedirs(OUT, exist_ok=True)


def iso(name, packing):
    d = os.path.join(OUT, name)
    subprocess.run([F, "rve", "test", "isotropic", "--packing", packing, "--p-max", "40e6",
                    "--increments", "78", "--out", d], check=True, capture_output=True)
    return os.path.join(d, "curve.csv")


ref = {"shipped": iso("iso_shipped", f"{C}/A_1MPa.pack"),
       "calibrated": iso("iso_calibrated", f"{C}/A_1MPa_cal.pack")}
tests = [("shipped", s, f"{C}/A_{p}MPa.pack", []) for s, p in ((1e6, "1"), (5e6, "5"), (10e6, "10"), (20e6, "20"))]
tests += [("calibrated", s, f"{C}/A_{p}MPa_cal.pack", []) for s, p in ((1e6, "1"), (5e6, "5"), (20e6, "20"))]
tests += [("calibrated", 10e6, f"{C}/A_10MPa_cal_s{k}.pack", []) for k in range(1, 6)]
tests += [("YADE", 10e6, f"{Y}/packing.xyr", ["--material", f"{Y}/material.toml"])]
print("| cells | cell | σ3 (MPa) | C* p (MPa) | C* q (MPa) | C* ε1 | largest q (MPa) at ε1 | q at 1 / 2 / 3 / 4 % (MPa) |")
print("|---|---|---|---|---|---|---|---|")
for kind, s3, pack, extra in tests:
    name = os.path.basename(pack).replace(".pack", "").replace(".xyr", "")
    d = os.path.join(OUT, f"bx_{kind}_{name}_{s3 / 1e6:g}")
    r = subprocess.run([F, "rve", "test", "biaxial", "--packing", pack, *extra, "--sigma3", f"{s3}",
                        "--axial-strain", "0.04", "--rate", "10", "--hydrostatic",
                        ref["calibrated" if kind == "calibrated" else "shipped"], "--out", d],
                       check=True, capture_output=True, text=True)
    last = r.stdout.strip().splitlines()[-1]
    rows = list(csv.DictReader(open(os.path.join(d, "curve.csv"))))
    q = [float(x["q"]) for x in rows]
    e = [float(x["eps1"]) for x in rows]
    i = max(range(len(q)), key=lambda k: q[k])
    at = [q[min(range(len(e)), key=lambda k: abs(e[k] - t))] / 1e6 for t in (0.01, 0.02, 0.03, 0.04)]
    if "none" in last:
        cs = "none | – | –"
    else:
        w = last.split()
        cs = f"{float(w[4]) / 1e6:.1f} | {float(w[6]) / 1e6:.1f} | {100 * float(w[2]):.2f} %"
    print(f"| {kind} | {name} | {s3 / 1e6:g} | {cs} | {q[i] / 1e6:.1f} at {100 * e[i]:.1f} % | "
          + " / ".join(f"{v:.1f}" for v in at) + " |")
