"""A run from Python and its q-eps1 curve read into pandas.

    python examples/python/run_q_eps1.py [OUT]

Runs a reduced case (the type-A cell on a 2 x 2 mesh, 5 load steps of
0.1 %) with a progress line per load step, then reads global.csv. The same
files as `fe2dem run` of that case. Ctrl-C stops it after the load step in
progress; running the script again with resume continues it.
"""

import sys
from pathlib import Path

import fe2dem

REPO = Path(__file__).resolve().parents[2]
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("runs/python-example")

case = fe2dem.Case({
    "name": "python-example",
    "specimen": {"width": 0.05, "height": 0.05, "nx": 2, "ny": 2},
    "loading": {"kind": "biaxial", "confining_pressure": 10e6,
                "strain_per_step": 1e-3, "axial_strain": 5e-3},
    "cell": {"packing": str(REPO / "cases" / "cells" / "A_10MPa.pack"),
             "consolidate": False},
    "heterogeneity": {"kind": "gaussian", "cv": 0.05, "seed": 7},
    "output": {"every": 1, "checkpoint_every": 1},
})


def progress(s):
    print(f"step {s['step']}/{s['total']}: eps1 {100 * s['eps1']:.2f} %, "
          f"q {s['q'] / 1e6:.3f} MPa, {s['newton_iterations']} Newton iterations")


resume = (out / "checkpoint.bin").exists()
run = fe2dem.run(case, out=out, resume=resume, overwrite=not resume, progress=progress)
g = run.global_table()
try:
    import pandas as pd
except ImportError:
    for e, q in zip(g["eps1"], g["q"]):
        print(f"{e:.4f}  {q / 1e6:.4f} MPa")
else:
    df = pd.DataFrame(g)
    print(df[["step", "eps1", "q", "porosity", "debonded_total"]].to_string(index=False))
