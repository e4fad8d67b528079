#!/bin/bash
# One more load step from a run's checkpoint, with [newton] keys changed:
#   tools/newton_study/one_step.sh FE2DEM BASE_RUN NAME AXIAL_STRAIN "key=value;key=value"
# copies BASE_RUN to NAME, sets loading.axial_strain (one step further than
# BASE_RUN) and the keys (each must already be in BASE_RUN/case.toml, which
# lists every key resolved), and resumes it; the log is NAME.log.
# VERB=-vv logs every iteration (what holds_summary.py reads); THREADS="--threads N"
# sets the thread count. The last line of NAME.log is the wall and user CPU time.
set -euo pipefail
VERB=${VERB:--v}
BIN=$1; BASE=$2; NAME=$3; STRAIN=$4; KV=${5:-}
rm -rf "$NAME"; cp -r "$BASE" "$NAME"
sed -i "s/^axial_strain = .*/axial_strain = $STRAIN/" "$NAME/case.toml"
IFS=';' read -ra P <<< "$KV"
for p in "${P[@]}"; do
  k=${p%%=*}; v=${p#*=}
  grep -q "^$k = " "$NAME/case.toml" || { echo "no key $k in $NAME/case.toml" >&2; exit 2; }
  sed -i "s/^$k = .*/$k = $v/" "$NAME/case.toml"
done
/usr/bin/time -f "%e s wall %U s user" "$BIN" run "$NAME/case.toml" --out "$NAME" --resume --no-report $VERB ${THREADS:-} > "$NAME.log" 2>&1
tail -2 "$NAME.log"
