#!/bin/sh
# The calibrated type-A cells at 10 MPa, seeds 1-5 (cases/README.md,
# "Calibrated cells"), and their single-cell isotropic P*.
# Run from the repository root after `cargo build --release`:
#   sh cases/cells/make_calibrated.sh [OUT_DIR]     (default cases/cells)
# Each seed takes about 15 s on one core of an idle machine.
set -e
F=${FE2DEM:-target/release/fe2dem}
OUT=${1:-cases/cells}
for s in 1 2 3 4 5; do
  "$F" rve prepare --type A --pressure 10e6 --seed "$s" --calibrated \
    --out "$OUT/A_10MPa_cal_s$s.pack"
  "$F" rve info "$OUT/A_10MPa_cal_s$s.pack" --json
  "$F" rve test isotropic --packing "$OUT/A_10MPa_cal_s$s.pack" --p-max 40e6 \
    --out "${TMPDIR:-/tmp}/fe2dem_iso_cal_s$s" | tail -1
done

# The calibrated cells at the other sigma3 of Table 2, as the paper makes
# them: the seed-2 cell (the one of the five that meets every Table 2 figure
# at 10 MPa) unloaded (1-7.5 MPa) or loaded (15, 20 MPa) isotropically, bonds
# intact. A few seconds each.
for p in 1 2 5 7.5 15 20; do
  "$F" rve prepare --type A --pressure 10e6 --seed 2 --calibrated \
    --to-pressure "${p}e6" --out "$OUT/A_${p}MPa_cal.pack"
  "$F" rve info "$OUT/A_${p}MPa_cal.pack" --json
done
