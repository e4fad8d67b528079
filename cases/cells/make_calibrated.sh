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
