#!/usr/bin/env bash
# demcal fill and SIGTERM / SIGINT (issue 15, docs/reliability.md): a tiny
# fill (300 parcels of 4.4 mm, one thread) is run uninterrupted; a second
# copy gets SIGTERM once it has logged its first check interval: it must
# exit 143, write PREFIX_checkpoint.partial.h5 and PREFIX.partial.json
# ("interrupted": true) and no PREFIX_checkpoint.h5 (an unsettled bed must
# not pass for a filled one); `--resume` must then finish with the
# uninterrupted run's result: the same PREFIX.json apart from the wall-time
# fields (bed height, voidage, settle time, steps, kinetic energy as
# printed) and the same final checkpoint (positions, velocities, spins and
# step count bit for bit, h5py), the partial files removed. A third copy
# gets SIGINT: exit 130.
# Tolerance: none (one thread; the checkpoint holds the whole DEM state, so
# the resumed run does the same operations in the same order).
set -u
DEMCAL="$1"; ROOT="$2"
PY=/usr/bin/python3
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive
ARGS=(fill --params "$ROOT/experiments_data/parameter_sets/measured.toml" --particles 300 --diameter-m 0.0044)
fail=0
ok() { echo "ok   $*"; }
bad() { echo "FAIL $*"; fail=1; }

"$DEMCAL" "${ARGS[@]}" --out "$TMP/ref" > /dev/null 2> "$TMP/ref.err"; rc=$?
[ $rc -eq 0 ] && [ -s "$TMP/ref.json" ] && [ -s "$TMP/ref_checkpoint.h5" ] && ok "uninterrupted fill: $(tail -1 "$TMP/ref.err")" \
  || { bad "uninterrupted fill: rc $rc"; tail -5 "$TMP/ref.err"; exit 1; }

# start a copy, wait for its first check-interval line, then signal it
interrupt() {  # $1 prefix, $2 signal
  "$DEMCAL" "${ARGS[@]}" --out "$1" > /dev/null 2> "$1.err" &
  local pid=$! i
  for i in $(seq 1 600); do
    grep -q "^t = " "$1.err" 2> /dev/null && break
    sleep 0.1
  done
  kill -"$2" $pid
  wait $pid
}
interrupt "$TMP/b" TERM; rc=$?
[ $rc -eq 143 ] && ok "SIGTERM: exit 143: $(grep -o 'interrupted by signal 15 at t = [0-9.]* s' "$TMP/b.err")" \
  || { bad "SIGTERM: rc $rc"; tail -3 "$TMP/b.err"; }
[ -s "$TMP/b_checkpoint.partial.h5" ] && ok "partial checkpoint written" || bad "no partial checkpoint"
[ ! -e "$TMP/b_checkpoint.h5" ] && [ ! -e "$TMP/b.json" ] && ok "no final checkpoint or result for an unsettled bed" \
  || bad "an interrupted fill left a final checkpoint or result"
$PY -c "import json,sys; j=json.load(open(sys.argv[1])); assert j['interrupted'] is True and j['settled'] is False, j" \
  "$TMP/b.partial.json" && ok "b.partial.json: interrupted, not settled" || bad "b.partial.json"
"$DEMCAL" "${ARGS[@]}" --out "$TMP/b" --resume > /dev/null 2> "$TMP/b2.err"; rc=$?
[ $rc -eq 0 ] && grep -q "resumed from" "$TMP/b2.err" && ok "resumed: $(grep -o 'resumed from .* at t = [0-9.]* s' "$TMP/b2.err" | sed "s|$TMP/||")" \
  || { bad "resume: rc $rc"; tail -3 "$TMP/b2.err"; }
$PY - "$TMP/ref.json" "$TMP/b.json" <<'EOF' && ok "resumed result = uninterrupted result (all fields but wall time)" || bad "resumed result differs"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:])
assert b["resumed"] is True and a["resumed"] is False and b["interrupted"] is False
for k in ("wall_time_s", "ms_per_step", "resumed"):
    a.pop(k); b.pop(k)
assert a == b, {k: (a[k], b.get(k)) for k in a if a[k] != b.get(k)}
EOF
[ ! -e "$TMP/b_checkpoint.partial.h5" ] && [ ! -e "$TMP/b.partial.json" ] && ok "partial files removed after the finished fill" \
  || bad "partial files left"
$PY - "$TMP/ref_checkpoint.h5" "$TMP/b_checkpoint.h5" <<'EOF' && ok "final checkpoints: positions, velocities, spins, step bit for bit equal" || bad "final checkpoints differ"
import sys, h5py, numpy as np
with h5py.File(sys.argv[1], "r") as a, h5py.File(sys.argv[2], "r") as b:
    for k in ("position_m", "velocity_m_s", "angular_velocity_rad_s"):
        assert np.array_equal(a[k][()], b[k][()]), k
    assert a.attrs["step"] == b.attrs["step"], (a.attrs["step"], b.attrs["step"])
EOF

interrupt "$TMP/c" INT; rc=$?
[ $rc -eq 130 ] && ok "SIGINT: exit 130" || { bad "SIGINT: rc $rc"; tail -3 "$TMP/c.err"; }
[ $fail -eq 0 ] && echo "fill interrupt: all checks passed" || exit 1
