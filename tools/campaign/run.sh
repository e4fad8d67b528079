#!/bin/bash
# The validation campaign (issue 14, docs/validation.md): runs the paper's
# cases with the shipped Newton defaults, writes each run's report, and keeps
# the small results in KEEP/CASE/ (report.json, report.md, global.csv,
# case.toml, timings.csv, the q-N figure), which tools/campaign/validation.py
# turns into docs/validation.md.
#
#   tools/campaign/run.sh RUNS_DIR [CASE ...]     (default: every case, below)
#
# Run from the repository root after `cargo build --release`. A case whose
# run folder exists is resumed (a killed campaign picks up where it stopped);
# a finished one is only re-reported. THREADS="--threads N" sets the threads.
# AXIAL_STRAIN=e runs the biaxial cases to e instead of their 6 % (a first
# pass to the paper's strains of interest); a later call without it resumes
# them to 6 %.
#
# CELLS=shipped (the default) runs cases/CASE.toml as they are.
# CELLS=calibrated swaps each type-A packing for its calibrated counterpart
# (cases/README.md, "Calibrated cells": the seed-2 cell brought to the case's
# sigma3), and each type-B packing for the calibrated seed-1 cell (at 10 MPa,
# or brought to 100 MPa), and keeps the results in docs/campaign/calibrated/. The
# shipped cells are the default because the calibrated ones, made to match
# the isotropic P*, are far stronger in drained biaxial loading than YADE's
# own cell of the paper's recipe and show no C* (docs/validation.md, "Which
# cells").
set -euo pipefail
. "$(dirname "$0")/lib.sh"
F=${FE2DEM:-target/release/fe2dem}
RUNS=${1:?usage: tools/campaign/run.sh RUNS_DIR [CASE ...]}
shift
CASES=("$@")
[ ${#CASES[@]} -gt 0 ] || CASES=(case_I case_II case_III case_IV case_V case_VI case_VII
  case_VIII case_IX case_X case_XI case_XII case_XIII hydrostatic case_I_28x28)
ROOT=$(pwd)
CELLS=${CELLS:-shipped}
case $CELLS in
  shipped) KEEP=docs/campaign; ISO_A=A_1MPa.pack; ISO_B=B_10MPa.pack ;;
  calibrated) KEEP=docs/campaign/calibrated; ISO_A=A_1MPa_cal.pack; ISO_B=B_10MPa_cal_s1.pack ;;
  *) echo "CELLS must be shipped or calibrated, found $CELLS" >&2; exit 2 ;;
esac
mkdir -p "$RUNS" "$KEEP"
# The hydrostatic references for C* (docs/model.md, "C* and P*"): the
# single-cell isotropic curve of each cell type, from a pressure at or below
# every sigma3 of that type (type A from 1 MPa, type B from 10 MPa) to past
# its knee. A few seconds each; kept beside the results.
for ref in "iso_A $ISO_A 40e6 78" "iso_B $ISO_B 150e6 70"; do
  set -- $ref
  if [ ! -f "$KEEP/$1/curve.csv" ]; then
    mkdir -p "$KEEP/$1"
    "$F" rve test isotropic --packing "cases/cells/$2" --p-max "$3" --increments "$4" \
      --out "$RUNS/$1" > "$RUNS/$1.log" 2>&1
    cp "$RUNS/$1/curve.csv" "$KEEP/$1/"
    tail -1 "$RUNS/$1.log" > "$KEEP/$1/p_star.txt"
  fi
done
for c in "${CASES[@]}"; do
  src="cases/$c.toml"
  [ -f "$src" ] || { echo "no case file $src" >&2; exit 2; }
  toml="$RUNS/$c.toml"
  # Paths made absolute; with CELLS=calibrated, A_10MPa.pack -> the seed-2
  # cell (the one of the five that meets every Table 2 figure),
  # A_<p>MPa.pack -> A_<p>MPa_cal.pack (the seed-2 cell brought to p), and
  # the type-B cells -> their calibrated seed-1 counterparts.
  if [ "$CELLS" = calibrated ]; then
    sed -E -e "s#^packing = \"cells/A_10MPa.pack\"#packing = \"$ROOT/cases/cells/A_10MPa_cal_s2.pack\"#" \
           -e "s#^packing = \"cells/A_([0-9.]+)MPa.pack\"#packing = \"$ROOT/cases/cells/A_\1MPa_cal.pack\"#" \
           -e "s#^packing = \"cells/B_10MPa.pack\"#packing = \"$ROOT/cases/cells/B_10MPa_cal_s1.pack\"#" \
           -e "s#^packing = \"cells/B_100MPa.pack\"#packing = \"$ROOT/cases/cells/B_100MPa_cal.pack\"#" \
           "$src" > "$toml"
  else
    sed -E -e "s#^packing = \"cells/#packing = \"$ROOT/cases/cells/#" "$src" > "$toml"
  fi
  grep -q "^packing = \"/" "$toml" || { echo "$src: packing line not rewritten" >&2; exit 2; }
  set_strain "$toml"
  out="$RUNS/$c"
  run_case "$c" "$toml" "$out" || continue
  hyd=
  case $(grep -m1 '^packing' "$toml") in
    *"/B_"*) hyd="--hydrostatic $KEEP/iso_B/curve.csv" ;;
    *) [ "$c" = hydrostatic ] || hyd="--hydrostatic $KEEP/iso_A/curve.csv" ;;
  esac
  "$F" report "$out" $hyd > "$RUNS/$c.report.log" 2>&1 || { echo "$c: report failed"; continue; }
  keep="$KEEP/$c"
  keep_results "$out" "$keep"
  # The mesh study's overlay (paper Fig. 23), beside the 28 x 28 results.
  if [ "$c" = case_I_28x28 ] && [ -f "$KEEP/case_I/global.csv" ]; then
    "$F" report --compare "$KEEP/case_I" "$out" --out "$RUNS/mesh_compare" > "$RUNS/mesh_compare.log" 2>&1 \
      && cp "$RUNS/mesh_compare/fig23_q_N.png" "$keep/" || echo "mesh study: compare failed"
  fi
done
