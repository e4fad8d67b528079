#!/usr/bin/env python3
"""docs/validation.md from the campaign's kept results (tools/campaign/run.sh):

    python3 tools/campaign/validation.py [KEEP_DIR] [OUT_MD]

KEEP_DIR (default docs/campaign) holds one folder per case with report.json
(whose `paper` object is the paper's row for the case), global.csv,
case.toml and timings.csv, and the isotropic references iso_A/ and iso_B/.
Every number in the document comes from those files; a case without results
is listed as not run. Standard library only.
"""
import csv
import json
import math
import os
import re
import statistics
import sys
import tomllib

KEEP = sys.argv[1] if len(sys.argv) > 1 else "docs/campaign"
OUT = sys.argv[2] if len(sys.argv) > 2 else "docs/validation.md"

CASES = ["case_I", "case_II", "case_III", "case_IV", "case_V", "case_VI", "case_VII",
         "case_VIII", "case_IX", "case_X", "case_XI", "case_XII", "case_XIII"]

# Tolerances of the verdicts, and why:
STRAIN_TOL = 0.2   # % of eps1: two load steps of 0.1 %, the resolution of the runs' outputs
CSTAR_TOL = 0.10   # relative: the figure for Cases IV-X
ANGLE_TOL = 8.0    # degrees: the figure for the band angles
PSTAR_TOL = 0.15   # relative: the figure for P*

# The paper's headline numbers that are not per case (docs/cases.md).
PAPER_P_STAR_SPECIMEN = 24.5   # MPa, Fig. 9
PAPER_P_STAR_ENVELOPE_A = 28.3  # MPa, Fig. 12
PAPER_P_STAR_ENVELOPE_B = 159.4  # MPa, Fig. 15


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


# The Table 2 cases whose band figures in the paper are maps of the mean
# particle rotation (Figs. 12 and 15: IV-X, XII, XIII). For the others
# (Figs. 7, 8, 10, 14: I, II, III, XI) the paper draws epsilon_v and epsilon_q,
# so their clearest band is compared from those fields alone.
ROTATION_CASES = {"IV", "V", "VI", "VII", "VIII", "IX", "X", "XII", "XIII"}
STRAIN_FIELDS = ("eps_q", "eps_v")


def like_the_paper(js):
    """The clearest band, and the band at the paper's strain, taken from the
    fields the paper drew for this case (the report's own choice over every
    field it searched is kept as clearest_band_any_field)."""
    if js.get("table2_case") in ROTATION_CASES:
        return js
    bands = [b for b in js.get("bands", []) if b["field"] in STRAIN_FIELDS]
    cb = js.get("clearest_band")
    if cb is None or cb["field"] in STRAIN_FIELDS:
        return js
    js["clearest_band_any_field"] = cb
    js["clearest_band"] = max(bands, key=lambda b: b["strength"]) if bands else None
    ap = js.get("band_at_paper_strain")
    if ap is not None and ap["field"] not in STRAIN_FIELDS:
        same = [b for b in bands if b["step"] == ap["step"]]
        js["band_at_paper_strain"] = max(same, key=lambda b: b["strength"]) if same else None
    return js


# The report's corner-strip rule (crates/fe2dem/src/report/bands.rs,
# Band::cuts_a_corner): a band whose axis ends on two adjacent sides of the
# specimen, both ends nearer their shared corner than CORNER_REACH of their
# side, only cuts across a corner. Reports written since the rule carry
# "corner_reach" and have no such bands. For the kept reports written before
# it, the same test is made here on each band's centre and tilt, in the
# specimen's box at that step from global.csv (0 <= x <= W (1 - eps3),
# 0 <= y <= H (1 - eps1)), and those bands are left out.
CORNER_REACH = 0.7


def cuts_a_corner(b, w, h):
    t = math.radians(b["tilt_deg"])
    d = (math.cos(t), math.sin(t))
    c = b["centre"]
    lo, hi = (0.0, 0.0), (w, h)
    s0, s1 = -1e300, 1e300
    for k in range(2):
        if abs(d[k]) < 1e-12:
            if not lo[k] <= c[k] <= hi[k]:
                return False
        else:
            a, e = (lo[k] - c[k]) / d[k], (hi[k] - c[k]) / d[k]
            s0, s1 = max(s0, min(a, e)), min(s1, max(a, e))
    if s1 <= s0:
        return False
    ends = [(c[0] + s * d[0], c[1] + s * d[1]) for s in (s0, s1)]
    tol = 1e-9 * max(w, h)

    def sides(q):
        dist = (q[0] - lo[0], hi[0] - q[0], q[1] - lo[1], hi[1] - q[1])
        return [i for i in range(4) if abs(dist[i]) <= tol]

    sa, sb = sides(ends[0]), sides(ends[1])
    if len(sa) != 1 or len(sb) != 1 or sa[0] // 2 == sb[0] // 2:
        return False
    v, hz = (sa[0], sb[0]) if sa[0] < 2 else (sb[0], sa[0])
    corner = (lo[0] if v == 0 else hi[0], lo[1] if hz == 2 else hi[1])

    def leg(q, side):
        return math.dist(q, corner) / (h if side < 2 else w)

    return max(leg(ends[0], sa[0]), leg(ends[1], sb[0])) < CORNER_REACH


def without_corner_strips(js, g, toml):
    """Drop the corner strips of a report written before the rule; the
    clearest band and the band at the paper's strain must not be one (the
    report is then to be rerun with the current binary)."""
    if "corner_reach" in js:
        return js
    w0, h0 = toml["specimen"]["width"], toml["specimen"]["height"]
    eps3 = {int(r["step"]): float(r["eps3"]) for r in g}

    def corner(b):
        e3 = eps3.get(int(b["step"]), 0.0)
        return cuts_a_corner(b, w0 * (1 - e3), h0 * (1 - b["eps1"]))

    dropped = [b for b in js.get("bands", []) if corner(b)]
    js["bands"] = [b for b in js.get("bands", []) if not corner(b)]
    js["corner_strips_dropped"] = len(dropped)
    for key in ("clearest_band", "band_at_paper_strain", "clearest_band_any_field"):
        b = js.get(key)
        if b is not None and corner(b):
            raise SystemExit(f"{js.get('case')}: the kept {key} is a corner strip; "
                             "re-report the run with the current binary")
    return js


def load(case, keep=None):
    d = os.path.join(keep or KEEP, case)
    if not os.path.isfile(os.path.join(d, "report.json")):
        return None
    g = rows(os.path.join(d, "global.csv"))
    with open(os.path.join(d, "case.toml"), "rb") as f:
        toml = tomllib.load(f)
    with open(os.path.join(d, "report.json")) as f:
        js = like_the_paper(without_corner_strips(json.load(f), g, toml))
    wall = ""
    t = os.path.join(d, "timings.csv")
    if os.path.isfile(t):
        w = sum(float(r["wall_seconds"]) for r in rows(t))
        wall = (f"Run time {w:.0f} s ({w / 60:.0f} min; the steps' wall seconds summed,"
                " on 1 or 2 threads of the shared 2-core machine: the notes below say"
                " which).")
    return js, g, toml, wall


def pct(v):
    return "–" if v is None else f"{100 * v:.1f} %"


def mpa(v):
    return "–" if v is None else f"{v / 1e6:.1f} MPa"


def verdict_strain(paper, ours):
    if paper is None:
        return "no paper figure"
    if ours is None:
        return "**differs**: not found"
    d = 100 * ours - paper
    if abs(d) <= STRAIN_TOL + 1e-9:
        return f"agrees ({d:+.1f} %)"
    return f"**differs** ({d:+.1f} %)"


def verdict_rel(paper, ours, tol):
    if paper is None:
        return "no paper figure"
    if ours is None:
        return "**differs**: not found"
    r = ours / paper - 1
    word = "agrees" if abs(r) <= tol else "**differs**"
    return f"{word} ({100 * r:+.0f} %, tolerance ±{100 * tol:.0f} %)"


def verdict_angle(paper, ours):
    if paper is None:
        return "no paper figure"
    if ours is None:
        return "**differs**: no band"
    d = ours - paper
    word = "agrees" if abs(d) <= ANGLE_TOL else "**differs**"
    return f"{word} ({d:+.0f}°, tolerance ±{ANGLE_TOL:.0f}°)"


def band_name(b):
    """The pattern a band's angle to sigma1 names (the rule is stated in the
    document): compaction band near 90 degrees, shear-enhanced compaction
    band between, compactive shear band near 45 degrees or below."""
    if b is None:
        return "no band"
    a = b["angle_to_sigma1_deg"]
    if a >= 75:
        kind = "compaction band"
    elif a >= 50:
        kind = "shear-enhanced compaction band"
    else:
        kind = "compactive shear band"
    bent = ", bent" if b.get("straight") is False else ""
    return f"{kind} ({b['field']}{bent}, {a:.0f}° to σ1)"


def angle_diff(a, b):
    """Smallest difference between two line angles (degrees, 0-90)."""
    d = (a - b) % 180.0
    return min(d, 180.0 - d)


def kind_of(b):
    """The kind alone, from a band's angle to sigma1 (the rule of band_name)."""
    a = b["angle_to_sigma1_deg"]
    return "CB" if a >= 75 else ("SECB" if a >= 50 else "CSB")


def paper_kinds(text):
    """The kinds the paper's Table 2 names in its last column."""
    t = text.lower().replace("shear-enhanced cb", "secb").replace("compactive shear band", "csb")
    words = set(re.findall(r"[a-z]+", t))
    kinds = set()
    if words & {"secb", "scb"}:
        kinds.add("SECB")
    if "csb" in words:
        kinds.add("CSB")
    if words & {"cb", "front"}:
        kinds.add("CB")
    return kinds


def inclined(b):
    """Not a compaction band by the naming rule (angle to sigma1 below 75
    degrees, |tilt| above 15)."""
    return b["angle_to_sigma1_deg"] < 75


def pattern_verdict(p, js):
    """Does the clearest band's kind match the paper's? For the paper's cross
    bands, both tilt signs must be among the bands at least half as strong as
    the strongest."""
    cb = js.get("clearest_band")
    want = paper_kinds(p.get("band", ""))
    if not want:
        return "no paper figure"
    if cb is None:
        return "**differs**: no band found"
    ours = kind_of(cb)
    ok = ours in want
    if "cross" in p.get("band", ""):
        # Two families: strong bands of both tilt signs, at least 20 degrees
        # apart (the detector's smallest separation of two bands), at one
        # output step (a band whose tilt drifts through 0 is one family).
        # Both families inclined: a compaction band by the naming rule
        # (near-horizontal) is not one of the paper's cross families, which
        # Table 3 tilts by 21-49 degrees.
        strong = [b for b in js.get("bands", []) if b["strength"] >= 0.5 * cb["strength"]
                  and inclined(b)]
        cross = any(a["step"] == b["step"] and (a["tilt_deg"] >= 0) != (b["tilt_deg"] >= 0)
                    and angle_diff(a["tilt_deg"], b["tilt_deg"]) >= 20.0
                    for a in strong for b in strong)
        return (("agrees" if ok and cross else "**differs**")
                + f" (clearest {ours}; {'two band families' if cross else 'one band family'} at one step)")
    return ("agrees" if ok else "**differs**") + f" (clearest {ours}, paper {'/'.join(sorted(want))})"


def equilibrium(g, toml):
    n_gp = 4 * toml["specimen"]["nx"] * toml["specimen"]["ny"]
    fr = [float(r["force_ratio"]) for r in g]
    ev = sum(int(r["cell_evaluations"]) for r in g) / n_gp / len(g)
    bad = sum(1 for r in g if int(r.get("unconverged", 0) or 0) > 0)
    holds = sum(int(r.get("holds", 0) or 0) for r in g)
    return (f"{len(g)} steps, ‖R‖/‖f‖ median {statistics.median(fr):.1e}, largest "
            f"{max(fr):.1e}; {bad} accepted out of balance; {ev:.1f} cell evaluations "
            f"per Gauss point per step; {holds} holds"), max(fr) <= 1e-2 and bad == 0


def case_section(case, data, out):
    out.append(f"### {case.replace('_', ' ').replace('case', 'Case')}\n")
    if data is None:
        out.append("Not run yet (`tools/campaign/run.sh RUNS " + case + "`).\n")
        return None
    js, g, toml, wall = data
    p = js.get("paper") or {}
    st = js["stages"]
    out.append(f"σ3 = {toml['loading']['confining_pressure'] / 1e6:g} MPa, cell "
               f"`{os.path.basename(toml['cell']['packing'])}`, "
               f"{toml['specimen']['nx']} × {toml['specimen']['ny']} Q8, to ε1 = "
               f"{100 * float(g[-1]['eps1']):.1f} %. {wall}\n")
    eq, ok = equilibrium(g, toml)
    out.append("| quantity | paper | fe2dem | verdict |")
    out.append("|---|---|---|---|")
    out.append(f"| equilibrium | every step ≤ 1e-2 (our standard) | {eq} | "
               f"{'in balance' if ok else '**not in balance**'} |")
    por = float(g[0]["porosity"])
    pp = p.get("porosity")
    out.append(f"| initial porosity | {'–' if pp is None else f'{pp:.3f}'} | {por:.3f} | "
               + ("–" if pp is None else
                  ("agrees" if abs(por - pp) <= 0.005 else "**differs**")
                  + f" ({por - pp:+.3f}, tolerance ±0.005)") + " |")
    out.append(f"| yield (first peak) ε1 | {p.get('yield_eps1_pct') or '–'} % | "
               f"{pct(st['yield_strain'])}, q = {mpa(st['yield_q'])} | "
               f"{verdict_strain(p.get('yield_eps1_pct'), st['yield_strain'])} |")
    out.append(f"| debonding peak ε1 | {p.get('debond_peak_eps1_pct') or '–'} % | "
               f"{pct(st['n_peak_strain'])} (N = {'–' if st['n_peak'] is None else int(st['n_peak'])}) | "
               f"{verdict_strain(p.get('debond_peak_eps1_pct'), st['n_peak_strain'])} |")
    if case == "case_I":
        sp = st["second_peak_strain"]
        out.append(f"| second peak, then softening (stage IV) | yes, by 6 % | "
                   f"{'at ' + pct(sp) if sp else 'not found'} | "
                   f"{'agrees' if sp else '**differs**: not reached'} |")
    c = js.get("c_star")
    out.append(f"| C* | {str(p.get('c_star_mpa')) + ' MPa' if p.get('c_star_mpa') else '–'} | "
               f"{mpa(c)} ({js.get('onset_rule', '')}) | "
               f"{verdict_rel(p.get('c_star_mpa'), None if c is None else c / 1e6, CSTAR_TOL)} |")
    cb = js.get("clearest_band")
    out.append(f"| band pattern | {p.get('band', '–')} | clearest: {band_name(cb)}"
               + (f", strength {cb['strength']:.2f} at ε1 = {pct(cb['eps1'])}" if cb else "")
               + f" | {pattern_verdict(p, js)} |")
    ref = js.get("band_at_paper_strain") or cb
    if p.get("band_to_sigma1_deg") is not None:
        a = ref["angle_to_sigma1_deg"] if ref else None
        at = f" at ε1 = {pct(ref['eps1'])}" if ref else ""
        out.append(f"| band angle to σ1 | {p['band_to_sigma1_deg']:.0f}° at "
                   f"{p.get('band_eps1_pct') or '–'} % | "
                   f"{'–' if a is None else f'{a:.0f}°'}{at} | "
                   f"{verdict_angle(p['band_to_sigma1_deg'], a)} |")
    for key, label in (("band_i_tilt_deg", "band I tilt"), ("band_ii_tilt_deg", "band II tilt")):
        if p.get(key) is not None:
            t = None
            other_sign = ""
            inclined_family = abs(p[key]) > 15
            if js.get("bands"):
                # The strongest detected band of the same sign (bands I and
                # II of Table 3 are the two families). An inclined family of
                # Table 3 (|tilt| > 15 degrees) is compared with inclined
                # bands only: a near-horizontal compaction band of the same
                # sign is not that family.
                same = [b for b in js["bands"] if (b["tilt_deg"] >= 0) == (p[key] >= 0)
                        and (not inclined_family or inclined(b))]
                near = ""
                # A near-horizontal band of Table 3 with none of its sign
                # here: the strongest near-horizontal band of the other sign
                # is the same band tilted the other way, and is judged.
                other_sign = ""
                if not same and not inclined_family:
                    same = [b for b in js["bands"] if not inclined(b)]
                    other_sign = "yes" if same else ""
                if same:
                    best = max(same, key=lambda b: b["strength"])
                    t = best["tilt_deg"]
                    at = pct(best["eps1"])
                    # Shown, not judged: the one nearest the paper's tilt.
                    n = min(same, key=lambda b: abs(b["tilt_deg"] - p[key]))
                    if n is not best:
                        near = (f"; nearest the paper's: {n['tilt_deg']:.0f}° at {pct(n['eps1'])}"
                                f" ({n['field']}, strength {n['strength']:.2f})")
            kind = "inclined band" if inclined_family else "band"
            which = ("the strongest near-horizontal band: none has the paper's sign"
                     if other_sign else f"the strongest {kind} of that sign")
            out.append(f"| {label} (Table 3) | {p[key]:.0f}° | "
                       f"{'–' if t is None else f'{t:.0f}° at {at} ({which}{near})'} | "
                       f"{verdict_angle(p[key], t)} |")
    fields = js.get("band_fields") or ["eps_q", "eps_v"]
    out.append(f"| fields searched for bands | ε_v, ε_q, θ̄ | {', '.join(fields)} | – |")
    other = js.get("clearest_band_any_field")
    if other:
        out.append(f"| clearest band in any field (θ̄ not in the paper's figure of this case) | – | "
                   f"{band_name(other)}, strength {other['strength']:.2f} at ε1 = {pct(other['eps1'])} | – |")
    d = js.get("tilt_drift")
    if d:
        whose = " (of the clearest band in any field)" if other else ""
        out.append(f"| band tilt over the run{whose} | – | {d['first_tilt_deg']:.0f}° at "
                   f"{pct(d['first_eps1'])} → {d['last_tilt_deg']:.0f}° at {pct(d['last_eps1'])} "
                   f"(range {d['min_tilt_deg']:.0f}° … {d['max_tilt_deg']:.0f}°) | – |")
    out.append("")
    fig = os.path.join(KEEP, case, "fig06_q_N.png")
    if os.path.isfile(fig):
        out.append(f"![{case}: q and N against ε1](campaign/{case}/fig06_q_N.png)\n")
    return js


def envelope(points):
    """Least-squares line q = a + b p through the C* points; P* where q = 0."""
    if len(points) < 2:
        return None
    mp = statistics.mean(p for p, _ in points)
    mq = statistics.mean(q for _, q in points)
    sxx = sum((p - mp) ** 2 for p, _ in points)
    if sxx == 0:
        return None
    b = sum((p - mp) * (q - mq) for p, q in points) / sxx
    a = mq - b * mp
    return -a / b if b != 0 else None


# Table 3: (σ3, C*) in MPa, Cases IV-X.
TABLE3_CSTAR = [(1, 8.7), (2, 9.6), (5, 12.1), (7.5, 14.0), (10, 15.6), (15, 18.7), (20, 22.8)]


def single_cell_cstar():
    """(p, q) at C* in Pa of the shipped type-A cells' drained biaxial
    tests (cells_biaxial.md, written by tools/campaign/cells_biaxial.py)."""
    f = os.path.join(KEEP, "cells_biaxial.md")
    pts = []
    if not os.path.isfile(f):
        return pts
    for line in open(f):
        c = [x.strip() for x in line.strip().strip("|").split("|")]
        if len(c) > 4 and c[0] == "shipped" and c[1].startswith("A_"):
            try:
                pts.append((float(c[3]) * 1e6, float(c[4]) * 1e6))
            except ValueError:
                pass
    return pts


def rerun_in_session_19():
    """The kept cases whose case.toml names session 18's hold settings (run
    in sessions 19 and 20 with the session-18 defaults' binary)."""
    names = []
    for case in CASES:
        f = os.path.join(KEEP, case, "case.toml")
        if os.path.isfile(f) and 'hold_start = "undamped"' in open(f).read():
            names.append(case[5:])
    return ", ".join(names) if names else "(none)"


def rerun_in_session_21():
    """The kept cases run with session 20's defaults (session 21):
    `tangent_every = "on_change"` in their case.toml."""
    names = []
    for case in CASES + ["hydrostatic", "case_I_28x28"]:
        f = os.path.join(KEEP, case, "case.toml")
        if os.path.isfile(f) and 'tangent_every = "on_change"' in open(f).read():
            names.append(case[5:] if case.startswith("case_") else case)
    return ", ".join(names) if names else "(none)"


def which_cells():
    """The single-cell drained biaxial tests of both cell sets
    (tools/campaign/cells_biaxial.py) beside Table 3's C*, and the calibrated
    cells' Case I beside the shipped ones'."""
    out = ["## Which cells", "",
           "The calibrated type-A cells (`cases/README.md`) were made to match the",
           "paper's isotropic P*. In drained biaxial loading they are far stronger than",
           "the shipped cells and than YADE's own cell of the paper's recipe, and most",
           "show no C* (their porosity reduction never leaves the hydrostatic trend by",
           "4 %). Single cells, `python3 tools/campaign/cells_biaxial.py` (C* by the",
           "departure rule against the isotropic curve of the same cell set from 1 MPa):", ""]
    f = os.path.join(KEEP, "cells_biaxial.md")
    if os.path.isfile(f):
        out += [open(f).read().strip(), ""]
    out += ["Table 3's C* (the paper's specimens with two weak points, not single cells) at",
            "the same σ3: 8.7 (1 MPa), 12.1 (5 MPa), 15.6 (10 MPa), 22.8 MPa (20 MPa).", ""]
    cal = os.path.join(KEEP, "calibrated")
    rows_ = []
    for case in CASES:
        a, b = load(case), load(case, cal)
        if b is None:
            continue
        for label, d in (("shipped", a), ("calibrated", b)):
            if d is None:
                rows_.append(f"| {case[5:]} | {label} | not run | – | – | – |")
                continue
            st = d[0]["stages"]
            rows_.append(f"| {case[5:]} | {label} | to {100 * float(d[1][-1]['eps1']):.1f} % | "
                         f"{pct(st['yield_strain'])}, {mpa(st['yield_q'])} | "
                         f"{'–' if st['n_max'] is None else int(st['n_max'])} at {pct(st['n_max_strain'])} | "
                         f"{mpa(d[0].get('c_star'))} |")
    if rows_:
        out += ["The same case with both cell sets:", "",
                "| case | cells | run | first peak of q | largest debonding N | C* |",
                "|---|---|---|---|---|---|"] + rows_ + [""]
    return out


def mesh_study():
    """Fig. 23: Case I on 14 x 14 and 28 x 28 elements, the global curves over
    the strains both ran, the first peak and the clearest band's width."""
    out = ["## Mesh study (Fig. 23)", ""]
    a, b = load("case_I"), load("case_I_28x28")
    if not (a and b):
        return out + ["Not run yet (needs `case_I` and `case_I_28x28`).", ""]
    qa = {r["step"]: float(r["q"]) for r in a[1]}
    common = [r for r in b[1] if r["step"] in qa]
    worst = max(common, key=lambda r: abs(float(r["q"]) / qa[r["step"]] - 1))
    d = float(worst["q"]) / qa[worst["step"]] - 1
    e_end = 100 * float(common[-1]["eps1"])
    wa = (a[0].get("clearest_band") or {}).get("width")
    wb = (b[0].get("clearest_band") or {}).get("width")
    sa, sb = a[0]["stages"], b[0]["stages"]
    mm = lambda w: "–" if w is None else f"{1e3 * w:.1f} mm"
    out += [f"The 28 × 28 run went to ε1 = {e_end:.1f} %. {b[3]}", "",
            "| quantity | paper | 14 × 14 | 28 × 28 | verdict |", "|---|---|---|---|---|",
            f"| q over ε1 ≤ {e_end:.1f} % ({len(common)} steps), largest difference | "
            f"\"only slight differences\" | – | {100 * d:+.1f} % at ε1 = {pct(float(worst['eps1']))} | "
            f"{'agrees' if abs(d) <= 0.05 else '**differs**'} (tolerance ±5 %, our reading of \"slight\") |",
            f"| first peak | – | {pct(sa['yield_strain'])}, q = {mpa(sa['yield_q'])} | "
            f"{pct(sb['yield_strain'])}, q = {mpa(sb['yield_q'])} | – |",
            f"| clearest band width (its FWHM) | bands alike in pattern and position (Fig. 24) | {mm(wa)} | {mm(wb)} | – |",
            f"| element size | – | {mm(h_of(a[2]))} | {mm(h_of(b[2]))} | – |",
            ""]
    out += band_by_band(a, b, e_end)
    # `fe2dem report --compare docs/campaign/case_I docs/campaign/case_I_28x28`
    # (its fig23_q_N.png), kept by tools/campaign/run.sh after the 28 x 28 run.
    if os.path.isfile(os.path.join(KEEP, "case_I_28x28", "fig23_q_N.png")):
        out += ["![Case I, 14 × 14 and 28 × 28: q and N against ε1]"
                "(campaign/case_I_28x28/fig23_q_N.png)", ""]
    return out


def h_of(toml):
    """The element size along the specimen's height."""
    sp = toml["specimen"]
    return sp["height"] / sp["ny"]


def band_by_band(a, b, e_end):
    """The strongest band of each mesh in eps_q and in eps_v at each output
    strain both reached past the first peak: its tilt, width and centre,
    so that the band pattern and its width can be set side by side (a width
    that halves with the element is mesh-dependent)."""
    first = a[0]["stages"].get("yield_strain") or 0.0
    best = lambda js, e, f: max((x for x in js.get("bands", [])
                                 if abs(x["eps1"] - e) < 1e-6 and x["field"] == f),
                                key=lambda x: x["strength"], default=None)
    strains = sorted({round(x["eps1"], 4) for x in a[0].get("bands", []) + b[0].get("bands", [])
                      if first - 1e-9 <= x["eps1"] <= e_end / 100 + 1e-9})
    lines = []
    for e in strains:
        for f in ("eps_q", "eps_v"):
            xa, xb = best(a[0], e, f), best(b[0], e, f)
            if not (xa or xb):
                continue
            cell = lambda x: "none" if x is None else (
                f"{x['tilt_deg']:+.0f}°, {1e3 * x['width']:.1f} mm wide, strength {x['strength']:.2f}, "
                f"centre y = {1e3 * x['centre'][1]:.0f} mm")
            lines.append(f"| {pct(e)} | {f} | {cell(xa)} | {cell(xb)} |")
    if not lines:
        return []
    return ["The strongest band of each field at each output strain both meshes reached past the "
            "first peak (tilt, width at half its strength, strength, centre height):", "",
            "| ε1 | field | 14 × 14 | 28 × 28 |", "|---|---|---|---|"] + lines + [""]


def seed_scatter():
    """The cases rerun with other packing seeds (tools/campaign/seeds.sh),
    beside the shipped seed-1 run."""
    d = os.path.join(KEEP, "seeds")
    if not os.path.isdir(d):
        return []
    runs = sorted(os.listdir(d))
    out = ["## Seed scatter", "",
           "The same case with the cells of other packing seeds of the shipped recipe "
           "(`tools/campaign/seeds.sh RUNS CASE SEED ...`; each cell is made as the "
           "shipped seed-1 cell is, and C* is taken against the same seed's isotropic "
           "curve). Seed 1 is the campaign's run above.", "",
           "| case | seed | initial porosity | isotropic P* of the cell | yield ε1, q | C* (paper) | clearest band | in balance |",
           "|---|---|---|---|---|---|---|---|"]
    for case in CASES:
        mine = [r for r in runs if r.startswith(case + "_s")]
        if not mine:
            continue
        main_run = load(case)
        iso = "iso_B" if main_run and "/B_" in main_run[2]["cell"]["packing"] else "iso_A"
        entries = [("1", main_run, os.path.join(KEEP, iso, "p_star.txt"))]
        entries += [(r.split("_s")[-1], load(r, d), os.path.join(d, r, "iso_p_star.txt")) for r in mine]
        cs = []
        for seed, data, pf in entries:
            if data is None:
                continue
            js, g, toml, _ = data
            p = js.get("paper") or {}
            st = js["stages"]
            ps = open(pf).read().split(":")[-1].strip() if os.path.isfile(pf) else "none"
            ps = "none by 40 MPa" if ps.startswith("none") else f"{float(ps) / 1e6:.1f} MPa"
            c = js.get("c_star")
            if c:
                cs.append(c / 1e6)
            _, ok = equilibrium(g, toml)
            short = float(g[-1]["eps1"]) < toml["loading"]["axial_strain"] - 1e-6
            to = f" (stopped at {pct(float(g[-1]['eps1']))})" if short else ""
            out.append(f"| {case[5:]} | {seed}{to} | {float(g[0]['porosity']):.3f} | {ps} | "
                       f"{pct(st['yield_strain'])}, {mpa(st['yield_q'])} | {mpa(c)} "
                       f"({p.get('c_star_mpa') or '–'}) | {band_name(js.get('clearest_band'))} | "
                       f"{'yes' if ok else '**no**'} |")
        if len(cs) >= 2:
            out.append(f"| {case[5:]} | all | – | – | – | mean {statistics.mean(cs):.1f}, "
                       f"sd {statistics.stdev(cs):.1f}, range {min(cs):.1f}–{max(cs):.1f} MPa "
                       f"over {len(cs)} seeds with a C* | – | – |")
    return out + [""]


def main():
    out = ["# Validation: fe2dem beside the paper, case by case", "",
           "Generated by `python3 tools/campaign/validation.py` from the results that",
           "`tools/campaign/run.sh RUNS_DIR` keeps in `docs/campaign/` (each case's",
           "`report.json`, `global.csv`, `case.toml`, `timings.csv`). Do not edit by hand:",
           "rerun the campaign (or one case of it) and regenerate.", "",
           "## How the runs are made", "",
           "- Cases: `cases/CASE.toml` as shipped, with their shipped cells (\"Which cells\"",
           "  below says why not the calibrated ones). Newton: the shipped defaults",
           "  (`docs/model.md`), every step tested on the force residual ‖R‖/‖f‖ ≤ 1e-2,",
           "  nothing accepted out of balance. Each kept `case.toml` names the",
           "  settings its run used. Cases " + rerun_in_session_19() + " were rerun in sessions 19–20",
           "  with session 18's defaults (`hold_tangent = \"pseudo_step\"`,",
           "  `hold_start = \"undamped\"`); " + rerun_in_session_21() + " in session 21 with session 20's",
           "  (`tangent_every` and `hold_tangent` \"on_change\", `hold_tangent_tolerance = 0.01`,",
           "  `hold_start = \"undamped_any\"`); the others were",
           "  made before session 14, with the holds' tangent at every evaluation",
           "  (`hold_tangent = \"evaluation\"`, `hold_start = \"damped\"`). The",
           "  defaults have moved on since (`docs/newton_study.md` sections 17–20);",
           "  they change the cost and the path past a peak, not the force test.",
           "  A case run only part of the way (a first",
           "  pass to the paper's strains of interest) says so in its line \"to ε1 = …\".",
           "- C*: the report's departure rule (`docs/model.md`, \"Drained biaxial test and C*\") against the",
           "  single-cell isotropic curve of the case's cell type, from 1 MPa (type A) or",
           "  10 MPa (type B), kept in `docs/campaign/iso_A/` and `iso_B/`.",
           f"- Verdicts: strains agree within ±{STRAIN_TOL} % (two load steps), C* within "
           f"±{100 * CSTAR_TOL:.0f} %, angles within ±{ANGLE_TOL:.0f}°, P* within "
           f"±{100 * PSTAR_TOL:.0f} %.",
           "- Band names from the clearest band's angle to σ1: ≥ 75° a compaction band",
           "  (CB; the paper's compaction fronts count as CB), 50–75° a shear-enhanced",
           "  compaction band (SECB), below 50° a compactive shear band (CSB). The paper's",
           "  cross bands also need two families at one output step: bands of both tilt",
           "  signs, at least 20° apart, each at least half as strong as the clearest,",
           "  and neither a compaction band (a near-horizontal band is not one of the",
           "  inclined families). Table 3's tilts of inclined bands (|tilt| > 15°) are",
           "  compared with the strongest inclined band of the same sign; the band",
           "  nearest the paper's tilt is shown beside it, not judged.",
           "- Bands are straight strips of the field; where no strip passes, a long,",
           "  slender connected cluster of its top 20 % is a \"bent\" band, with the tilt",
           "  of the band as a whole (`crates/fe2dem/src/report/bands.rs`, step 6).",
           "- A strip that only cuts across a corner (its ends on adjacent sides, both",
           f"  within {CORNER_REACH} of their side from the shared corner) is not a band",
           "  through the specimen. Reports written since session 14 leave such strips",
           "  out; for the kept reports written before, the same test is made here on",
           "  each band's centre and tilt, in the specimen's box at that step",
           "  (`tools/campaign/validation.py`, `cuts_a_corner`), and the strips are left",
           "  out of the comparisons. No clearest band is one.",
           "- Fields searched: ε_q and ε_v; since session 12 also the mean particle",
           "  rotation θ̄ (the paper's Figs. 12 and 15) as θ̄ (`theta_ccw`) and as −θ̄",
           "  (`theta_cw`), since the two families of a cross turn their disks in",
           "  opposite senses. Cases whose kept report predates it were searched in ε_q",
           "  and ε_v only; each case's table says which fields its report searched.",
           "  The clearest band is compared from the fields the paper drew for the case:",
           "  θ̄ too for IV–X, XII and XIII (Figs. 12, 15), ε_q and ε_v alone for I, II,",
           "  III and XI (Figs. 7, 8, 10, 14); a stronger θ̄ band of those four is listed",
           "  beside it.",
           "- One seed (the cases' heterogeneity seed and the shipped cell, seed 1): no",
           "  scatter over seeds is measured here.", ""]
    summary = ["## Summary", "", "| case | σ3 (MPa) | paper's band | fe2dem's clearest band | C* paper | C* fe2dem | in balance |",
               "|---|---|---|---|---|---|---|"]
    sections = ["## Case by case", ""]
    cstar_points = []
    for case in CASES:
        data = load(case)
        js = case_section(case, data, sections)
        if data is None:
            summary.append(f"| {case[5:]} | – | – | not run yet | – | – | – |")
            continue
        js, g, toml, _ = data
        p = js.get("paper") or {}
        _, ok = equilibrium(g, toml)
        c = js.get("c_star")
        summary.append(f"| {case[5:]} | {toml['loading']['confining_pressure'] / 1e6:g} | "
                       f"{p.get('band', '–')} | {band_name(js.get('clearest_band'))} | "
                       f"{p.get('c_star_mpa') or '–'} | {mpa(c)} | {'yes' if ok else '**no**'} |")
        # The envelope's points (Fig. 12): C* as (p, q) of the type-A cases
        # with weak points (IV-X).
        if case in ("case_IV", "case_V", "case_VI", "case_VII", "case_VIII", "case_IX", "case_X") and c:
            s3 = toml["loading"]["confining_pressure"]
            cstar_points.append((c, 2 * (c - s3)))
    total = 0.0
    for case in CASES + ["hydrostatic", "case_I_28x28"]:
        t = os.path.join(KEEP, case, "timings.csv")
        if os.path.isfile(t):
            total += sum(float(r["wall_seconds"]) for r in rows(t))
    out += summary + ["", f"The runs kept here took {total / 60:.0f} min in all on this 2-core machine "
                      "(2 threads, shared with builds; each case's own time is in its section). "
                      "The single-cell tests of \"Which cells\" take about a minute.", ""]
    out += ["## P* and the envelope", "", "| quantity | paper | fe2dem | verdict |", "|---|---|---|---|"]
    for ref, label in (("iso_A", "type-A single cell, isotropic knee (1 MPa start)"),
                       ("iso_B", "type-B single cell, isotropic knee (10 MPa start)")):
        f = os.path.join(KEEP, ref, "p_star.txt")
        ours = open(f).read().split(":")[-1].strip() if os.path.isfile(f) else None
        paper = PAPER_P_STAR_ENVELOPE_A if ref == "iso_A" else PAPER_P_STAR_ENVELOPE_B
        v = None if ours in (None, "none") else float(ours) / 1e6
        out.append(f"| {label} | {paper} MPa (the envelope's P*; no single-cell figure) | "
                   f"{'–' if v is None else f'{v:.1f} MPa'} | {verdict_rel(paper, v, PSTAR_TOL)} |")
    hyd = load("hydrostatic")
    if hyd:
        v = hyd[0].get("p_star")
        out.append(f"| hydrostatic specimen P* (Fig. 9) | {PAPER_P_STAR_SPECIMEN} MPa | {mpa(v)} | "
                   f"{verdict_rel(PAPER_P_STAR_SPECIMEN, None if v is None else v / 1e6, PSTAR_TOL)} |")
    else:
        out.append(f"| hydrostatic specimen P* (Fig. 9) | {PAPER_P_STAR_SPECIMEN} MPa | not run yet | – |")
    # Fig. 12's envelope is the paper's pure-DEM one (single cells in drained
    # biaxial tests); Table 3's C* are the specimens'. Both are fitted, and
    # Table 3's own points too, so that the two readings stand side by side.
    cells = single_cell_cstar()
    e = envelope(cells)
    out.append(f"| envelope P* (Fig. 12 as the paper made it: single type-A cells, drained biaxial, linear fit) | "
               f"{PAPER_P_STAR_ENVELOPE_A} MPa | "
               + (f"{e / 1e6:.1f} MPa from {len(cells)} cells" if e else f"– ({len(cells)} C* points)")
               + f" | {verdict_rel(PAPER_P_STAR_ENVELOPE_A, None if e is None else e / 1e6, PSTAR_TOL)} |")
    e = envelope(cstar_points)
    t3 = envelope([(c * 1e6, 2 * (c - s3) * 1e6) for s3, c in TABLE3_CSTAR])
    out.append(f"| envelope P* (the specimens' C* of IV–X, as Table 3; the paper's Table 3 points give "
               f"{t3 / 1e6:.1f} MPa) | {PAPER_P_STAR_ENVELOPE_A} MPa | "
               + (f"{e / 1e6:.1f} MPa from {len(cstar_points)} points" if e else
                  f"– ({len(cstar_points)} C* points; two are needed)")
               + f" | {verdict_rel(PAPER_P_STAR_ENVELOPE_A, None if e is None else e / 1e6, PSTAR_TOL)} |")
    out += ["",
            "Two readings of the envelope. Fig. 12's yield points, and so its P* = 28.3 MPa, "
            "come from pure-DEM biaxial tests of the RVE alone (the paper's caption). Table 3 "
            "sets its C* beside the specimens' Cases IV–X and refers to Fig. 9 for the "
            "definition; whether they are the specimens' C* or the single cell's at the same σ3, "
            "the paper does not say. The first row is Fig. 12's construction on the shipped "
            "cells (\"Which cells\"); the second fits the specimens' C*. Table 3's own points, "
            "fitted the same way, cross q = 0 at the value in the row's label, near but not at "
            "Fig. 12's 28.3 MPa. Either way fe2dem's envelope is about a quarter low, as its "
            "cells' isotropic knee is.", ""]
    out += mesh_study()
    out += seed_scatter()
    out += sections
    out += which_cells()
    notes = os.path.join(KEEP, "notes.md")
    if os.path.isfile(notes):
        out += ["## Where fe2dem and the paper differ, and why", "", open(notes).read().strip(), ""]
    with open(OUT, "w") as f:
        f.write("\n".join(out) + "\n")
    print(f"{OUT} written")


if __name__ == "__main__":
    main()
