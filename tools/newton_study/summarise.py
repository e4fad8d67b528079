#!/usr/bin/env python3
"""Summarise a Newton study: one row per run folder (global.csv)."""
import csv, sys, os, statistics as st
tag = sys.argv[1]; ng = int(sys.argv[2])
d = os.path.join(os.environ.get("STUDY_DIR", "runs/newton_study"), tag)
walls = {}
if os.path.exists(f"{d}/summary.txt"):
    for line in open(f"{d}/summary.txt"):
        p = line.split()
        walls[p[0]] = (p[1], p[2].split('=')[1])
print(f"| combination | rc | wall s | iters/step | cell evals/GP/step | FR pre-peak median / max | FR post-peak median / max | steps > 1e-2 |")
print("|---|---|---|---|---|---|---|---|")
for name in walls:
    f = f"{d}/{name}/global.csv"
    if not os.path.exists(f):
        print(f"| {name} | {walls[name][0]} | {walls[name][1]} | – | – | – | – | – |"); continue
    rows = list(csv.DictReader(open(f)))
    rows = [r for r in rows if int(r['step']) > 0]
    if not rows:
        continue
    eps = [float(r['eps1']) for r in rows]; q = [float(r['q']) for r in rows]
    fr = [float(r['force_ratio']) for r in rows]
    it = [int(r['newton_iterations']) for r in rows]
    ce = [int(r.get('cell_evaluations', 0) or 0) for r in rows]
    # first peak: max q up to 2.5 % axial strain
    early = [i for i, e in enumerate(eps) if e <= 0.025]
    ip = max(early, key=lambda i: q[i]) if early else 0
    pre, post = fr[:ip + 1], fr[ip + 1:]
    fmt = lambda v: f"{st.median(v):.1e} / {max(v):.1e}" if v else "–"
    bad = sum(1 for v in fr if v > 1e-2)
    print(f"| {name} | {walls[name][0]} | {walls[name][1]} | {st.mean(it):.2f} | {st.mean(ce)/ng:.2f} | {fmt(pre)} | {fmt(post)} | {bad} / {len(fr)} |")
