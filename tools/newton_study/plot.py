#!/usr/bin/env python3
"""Overlay q–ε1 (and debonding per step) of several runs' global.csv.

usage: plot.py OUT.png TITLE LABEL=RUN_DIR ...   (needs matplotlib)
Steps accepted without convergence (force_ratio > 1e-2) are marked x.
"""
import csv, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

out, title, runs = sys.argv[1], sys.argv[2], sys.argv[3:]
fig, (a, b) = plt.subplots(2, 1, figsize=(7, 7), sharex=True,
                           gridspec_kw={"height_ratios": [2, 1]})
for spec in runs:
    label, d = spec.split("=", 1)
    rows = [r for r in csv.DictReader(open(f"{d}/global.csv")) if int(r["step"]) > 0]
    e = [100 * float(r["eps1"]) for r in rows]
    q = [float(r["q"]) / 1e6 for r in rows]
    n = [int(r["debonded_step"]) for r in rows]
    fr = [float(r.get("force_ratio", 0) or 0) for r in rows]
    line, = a.plot(e, q, "-", lw=1.2, label=label)
    bad = [(x, y) for x, y, f in zip(e, q, fr) if f > 1e-2]
    if bad:
        a.plot(*zip(*bad), "x", color=line.get_color(), ms=5)
    b.plot(e, n, "-", lw=1.0, color=line.get_color())
a.set_ylabel("q = σ1 − σ3 (MPa)")
a.set_title(title + "\n(x: step left with ‖R‖/‖f‖ > 1e-2)", fontsize=10)
a.legend(fontsize=7)
a.grid(alpha=0.3)
b.set_ylabel("bonds broken per step, N")
b.set_xlabel("axial strain ε1 (%)")
b.grid(alpha=0.3)
fig.tight_layout()
fig.savefig(out, dpi=110)
