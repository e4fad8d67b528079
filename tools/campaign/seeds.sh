#!/bin/bash
# Seed scatter of one case (docs/validation.md, "Seed scatter"): the case run
# with the cells of other packing seeds of the shipped recipe, each brought
# to the case's sigma3 as the shipped seed-1 cells are (cases/README.md), and
# its C* taken against the same seed's isotropic curve from 1 MPa (type A)
# or 10 MPa (type B).
#
#   tools/campaign/seeds.sh RUNS_DIR CASE SEED ...
#
# Run from the repository root after `cargo build --release`. Keeps each
# run's small results in docs/campaign/seeds/CASE_sSEED/, as run.sh does.
# AXIAL_STRAIN=e runs to e instead of the case's own strain; FE2DEM and
# THREADS as in run.sh. A seed whose run folder exists is resumed.
set -euo pipefail
. "$(dirname "$0")/lib.sh"
F=${FE2DEM:-target/release/fe2dem}
RUNS=${1:?usage: tools/campaign/seeds.sh RUNS_DIR CASE SEED ...}
CASE=${2:?usage: tools/campaign/seeds.sh RUNS_DIR CASE SEED ...}
shift 2
[ $# -gt 0 ] || { echo "name at least one seed" >&2; exit 2; }
src="cases/$CASE.toml"
[ -f "$src" ] || { echo "no case file $src" >&2; exit 2; }
pack=$(sed -nE 's#^packing = "cells/([AB])_([0-9.]+)MPa.pack".*#\1 \2#p' "$src")
[ -n "$pack" ] || { echo "$src: its packing is not a shipped A_/B_<p>MPa cell" >&2; exit 2; }
read -r TYPE P <<< "$pack"
case $TYPE in
  A) ISO_P=1e6; ISO_MAX=40e6; ISO_N=78 ;;
  B) ISO_P=10e6; ISO_MAX=150e6; ISO_N=70 ;;
esac
mkdir -p "$RUNS/cells"
for s in "$@"; do
  cell="$RUNS/cells/${TYPE}_${P}MPa_s$s.pack"
  iso="$RUNS/cells/${TYPE}_iso_s$s.pack"
  to() { [ "$1" = 10 ] || [ "$1" = 10e6 ] && echo "" || echo "--to-pressure $1"; }
  [ -f "$cell" ] || "$F" rve prepare --type "$TYPE" --pressure 10e6 --seed "$s" \
    $(to "${P}e6") --out "$cell" > "$RUNS/cells/prepare_${P}_s$s.log" 2>&1
  [ -f "$iso" ] || "$F" rve prepare --type "$TYPE" --pressure 10e6 --seed "$s" \
    $(to "$ISO_P") --out "$iso" > "$RUNS/cells/prepare_iso_s$s.log" 2>&1
  ref="$RUNS/iso_${TYPE}_s$s"
  [ -f "$ref/curve.csv" ] || "$F" rve test isotropic --packing "$iso" --p-max "$ISO_MAX" \
    --increments "$ISO_N" --out "$ref" > "$ref.log" 2>&1
  name="${CASE}_s$s"
  toml="$RUNS/$name.toml"
  sed -E "s#^packing = \"cells/[^\"]*\"#packing = \"$(realpath "$cell")\"#" "$src" > "$toml"
  set_strain "$toml"
  out="$RUNS/$name"
  run_case "$name" "$toml" "$out" || continue
  "$F" report "$out" --hydrostatic "$ref/curve.csv" > "$RUNS/$name.report.log" 2>&1 || { echo "$name: report failed"; continue; }
  keep="docs/campaign/seeds/$name"
  keep_results "$out" "$keep"
  cp "$ref/curve.csv" "$keep/iso_curve.csv"
  tail -1 "$ref.log" > "$keep/iso_p_star.txt"
done
