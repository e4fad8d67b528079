# Shared by run.sh and seeds.sh (sourced; F, RUNS and THREADS set by them).

# set_strain TOML: AXIAL_STRAIN=e, when set, replaces the case's axial strain.
set_strain() {
  if [ -n "${AXIAL_STRAIN:-}" ]; then
    sed -i -E "s/^axial_strain = [0-9.e-]+/axial_strain = $AXIAL_STRAIN/" "$1"
  fi
}

# run_case NAME TOML OUT: runs (or resumes, when OUT holds a run) one case,
# logging to RUNS/NAME.log; fails, after saying so, if the run fails.
run_case() {
  local name=$1 toml=$2 out=$3 resume=
  [ -f "$out/run.log" ] && resume=--resume
  echo "== $name ($(date -u +%H:%M:%S))"
  if ! /usr/bin/time -f "$name: %e s wall %U s user" "$F" run "$toml" --out "$out" $resume \
    --no-report -v ${THREADS:-} > "$RUNS/$name.log" 2>&1; then
    echo "$name: run failed (see $RUNS/$name.log)"; tail -3 "$RUNS/$name.log"; return 1
  fi
  tail -1 "$RUNS/$name.log"
}

# keep_results OUT KEEP: the run's small results, which validation.py reads.
keep_results() {
  mkdir -p "$2"
  cp "$1/report.json" "$1/report.md" "$1/global.csv" "$1/case.toml" "$1/timings.csv" "$2/"
  cp "$1/figures/fig06_q_N.png" "$2/" 2>/dev/null || true
}
