#!/usr/bin/env python3
"""Per attempt and damped pseudo-step of a `-vv` run log: the undamped
|R|/|f| at its last iteration and its iteration count ("ratio/iterations"),
in order; and each load step's summary line.

    tools/newton_study/holds_summary.py RUN.log ...
"""
import re
import sys

ITER = re.compile(r"iteration (\d+): .*\|R\|/\|f\| = ([0-9.e+-]+)")
for f in sys.argv[1:]:
    seq, cur, n = [], None, 0
    for line in open(f):
        line = re.sub(r"\x1b\[[0-9;]*m", "", line)
        m = ITER.search(line)
        if m:
            n += 1
            if m.group(1) == "1" and cur:
                seq.append(cur)
            cur = (int(m.group(1)), float(m.group(2)))
        if "INFO load step" in line and "iterations" in line:
            print(f, line.strip()[28:140])
    if cur:
        seq.append(cur)
    print(f, "attempts and pseudo-steps:", len(seq), "iterations:", n)
    print(" ".join("%.3f/%d" % (r, i) for i, r in seq))
