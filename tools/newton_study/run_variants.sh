#!/usr/bin/env bash
# Runs BASE_CASE once per variant, each with its own [newton] table (the
# base case's is dropped); logs and global.csv under $STUDY_DIR/TAG/NAME.
# Used for the Newton study of docs/newton_study.md.
# usage: run_study.sh BASE_CASE TAG "name|newton-lines" ...
set -u
base=$1; tag=$2; shift 2
bin=${FE2DEM:-$(dirname "$0")/../../target/release/fe2dem}
dir=${STUDY_DIR:-runs/newton_study}/$tag
mkdir -p $dir
for spec in "$@"; do
  name=${spec%%|*}; lines=${spec#*|}
  case=$dir/$name.toml
  # base case without its [newton] table, plus ours
  python3 - "$base" "$case" "$lines" <<'PY'
import sys,re,os
base,out,lines=sys.argv[1:]
s=open(base).read()
# drop [newton] table
s=re.sub(r'\n\[newton\][^\[]*', '\n', s)
s=s.replace('packing = "cells/', 'packing = "'+os.path.dirname(os.path.abspath(base))+'/cells/')
s+= '\n[newton]\n' + lines.replace(';','\n') + '\n'
open(out,'w').write(s)
PY
  rm -rf $dir/$name
  start=$(date +%s.%N)
  $bin run $case --out $dir/$name --no-report > $dir/$name.out 2>&1
  rc=$?
  end=$(date +%s.%N)
  echo "$name rc=$rc wall=$(python3 -c "print(round($end-$start,1))")" >> $dir/summary.txt
done
