#!/bin/sh
# The calibrated cells (cases/README.md, "Calibrated cells"): type A at
# 10 MPa, seeds 1-5, with their single-cell isotropic P*, and at the other
# sigma3; type B at 10 MPa, seeds 1-5, with their P* and yield envelopes,
# and at 100 MPa.
# Run from the repository root after `cargo build --release`:
#   sh cases/cells/make_calibrated.sh [OUT_DIR]     (default cases/cells)
# Each type-A seed takes about 15 s on one core of an idle machine.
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

# The calibrated type-B cells at 10 MPa, seeds 1-5 (cases/README.md,
# "Calibrated cells (type B, ...)"), with the single-cell isotropic P*
# (to 250 MPa) and the yield envelope of each: 15 drained biaxial tests,
# sigma3 = 10, 20, ..., 150 MPa, plus the hydrostatic reference from
# 10 MPa. About 20 s of CPU per seed, most of it the envelope.
S3=10e6,20e6,30e6,40e6,50e6,60e6,70e6,80e6,90e6,100e6,110e6,120e6,130e6,140e6,150e6
T=${TMPDIR:-/tmp}
for s in 1 2 3 4 5; do
  "$F" rve prepare --type B --pressure 10e6 --seed "$s" --calibrated \
    --out "$OUT/B_10MPa_cal_s$s.pack"
  "$F" rve info "$OUT/B_10MPa_cal_s$s.pack" --json
  "$F" rve test isotropic --packing "$OUT/B_10MPa_cal_s$s.pack" --p-max 250e6 \
    --out "$T/fe2dem_iso_Bcal_s$s" | tail -1
  "$F" rve envelope --packing "$OUT/B_10MPa_cal_s$s.pack" --sigma3 "$S3" \
    --reference-p-max 250e6 --out "$T/fe2dem_env_Bcal_s$s" | tail -1
done

# Case XIII's cell: seed 1 (the seed closest to Table 2 at 10 MPa) brought
# isotropically to 100 MPa, bonds intact, as the paper does.
"$F" rve prepare --type B --pressure 10e6 --seed 1 --calibrated \
  --to-pressure 100e6 --out "$OUT/B_100MPa_cal.pack"
"$F" rve info "$OUT/B_100MPa_cal.pack" --json
