#!/usr/bin/env python3
"""Where the DEM steps of a run go, from its -vv log (stderr of
`fe2dem run ... -vv`): per load step and in all, the DEM steps of the
undamped iterations, of the first damped pseudo-step and of the holds.

usage: dem_split.py LOG [--steps]

Reads the solver's lines: 'trying damped holds' starts the damped part of a
sub-step; the material's 'cell evaluation: N DEM steps ... least M (hold)'
line follows each evaluation (M > 0 in a hold, 0 otherwise); an evaluation
with M = 0 after a hold starts the next sub-step, undamped; 'load step K:
... iterations' ends load step K.
"""
import re
import sys

EVAL = re.compile(r"cell evaluation: (\d+) DEM steps, at most (\d+) per cell, least (\d+)")
STEP = re.compile(r"load step (\d+): (\d+) iterations")
KINDS = ("undamped", "first_pseudo", "hold")


def main():
    path = sys.argv[1]
    per_step = "--steps" in sys.argv
    total = {k: [0, 0] for k in KINDS}  # DEM steps, evaluations
    cur = {k: [0, 0] for k in KINDS}
    damped = held = False
    if per_step:
        print("step  " + "  ".join(f"{k:>22}" for k in KINDS) + "   (DEM steps / evaluations)")
    for line in open(path, errors="replace"):
        if "trying damped holds" in line:
            damped = True
            continue
        m = EVAL.search(line)
        if m:
            steps, least = int(m.group(1)), int(m.group(3))
            if least > 0:
                kind, held = "hold", True
            elif held:
                # after the holds a new sub-step starts undamped
                kind, damped, held = "undamped", False, False
            else:
                kind = "first_pseudo" if damped else "undamped"
            cur[kind][0] += steps
            cur[kind][1] += 1
            continue
        m = STEP.search(line)
        if m and "cuts" in line:
            if per_step:
                print(f"{int(m.group(1)):4d}  " + "  ".join(f"{cur[k][0]:>14d} / {cur[k][1]:>5d}" for k in KINDS))
            for k in KINDS:
                total[k][0] += cur[k][0]
                total[k][1] += cur[k][1]
            cur = {k: [0, 0] for k in KINDS}
            damped = held = False
    allsteps = sum(v[0] for v in total.values()) or 1
    for k in KINDS:
        s, e = total[k]
        print(f"{k:>13}: {s:>12d} DEM steps ({100 * s / allsteps:5.1f} %) in {e:>5d} evaluations")


if __name__ == "__main__":
    main()
