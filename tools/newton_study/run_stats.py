#!/usr/bin/env python3
"""The Newton study's figures of runs (global.csv and timings.csv), for the
steps before and after PEAK (a step number: steps <= PEAK are "before"):

    tools/newton_study/run_stats.py PEAK LABEL=RUN_DIR ...

Per range: steps, force ratio median / largest, iterations per step mean
(largest), cell evaluations per Gauss point per step, steps with holds,
DEM steps, and the cells' wall seconds (timings.csv; ranking only on a
shared machine).
"""
import csv
import statistics
import sys


def stats(rows, times, n_gp):
    if not rows:
        return "-"
    fr = [float(r["force_ratio"]) for r in rows]
    it = [int(r["newton_iterations"]) for r in rows]
    ev = sum(int(r["cell_evaluations"]) for r in rows) / n_gp / len(rows)
    holds = sum(1 for r in rows if int(r.get("holds", 0) or 0) > 0)
    dem = sum(int(r["dem_steps"]) for r in rows)
    cell = sum(float(t["cell_seconds"]) for t in times)
    return (
        f"{len(rows)} steps | {statistics.median(fr):.1e} / {max(fr):.1e} | "
        f"{statistics.mean(it):.1f} ({max(it)}) | {ev:.1f} | {holds} | "
        f"{dem / 1e6:.1f} M | {cell:.0f} s"
    )


peak = int(sys.argv[1])
for spec in sys.argv[2:]:
    label, d = spec.split("=", 1)
    rows = [r for r in csv.DictReader(open(f"{d}/global.csv")) if int(r["step"]) > 0]
    times = list(csv.DictReader(open(f"{d}/timings.csv")))
    # Gauss points: the least evaluations per iteration of any step (the
    # first step also counts the evaluation at the unloaded state).
    n_gp = min(int(r["cell_evaluations"]) // max(int(r["newton_iterations"]), 1) for r in rows)
    before = [(r, t) for r, t in zip(rows, times) if int(r["step"]) <= peak]
    after = [(r, t) for r, t in zip(rows, times) if int(r["step"]) > peak]
    for name, part in (("before", before), ("after", after), ("all", before + after)):
        print(f"{label} | {name} | " + stats([p[0] for p in part], [p[1] for p in part], n_gp))
