#!/bin/sh
# The end-to-end tests in several processes at once, one test thread each: the embedded
# interpreter is one per process, and each scene's GL context belongs to the thread that made it,
# so the tests can share no process but processes can run side by side. Each argument is one
# process's group of filters (libtest's substring match, separated by spaces); the first process
# runs every other test (`--skip` for each filter), so every test runs once. Each process writes
# its own log, printed when all have ended; the script fails if any failed. `make test` builds the
# test binary first (`--no-run`), so no process compiles. docs/testing.md has the split and what
# each group costs.
#
# usage: setup/test-e2e.sh "FILTER..." ["FILTER..." ...]   (CARGO: the cargo to run, default `cargo`)
set -u
cargo=${CARGO:-cargo}
logs=$(mktemp -d "${TMPDIR:-/tmp}/flowbench-e2e.XXXXXX")
skips=""
for group in "$@"; do
  for f in $group; do
    skips="$skips --skip $f"
  done
done
# Runs the test binary with these arguments into the log $1, and notes its wall time there.
run() {
  log=$1
  shift
  t0=$(date +%s)
  $cargo test --release --locked --test tests -- --test-threads=1 "$@" >"$log" 2>&1
  rc=$?
  echo "(this process: $(($(date +%s) - t0)) s)" >>"$log"
  return $rc
}
# What the machine gave the run: a VM's steal time (its host's cores serving other machines) and
# the load, so that a slow run can be told from slower tests. /proc/stat counts in 1/100 s.
steal() { awk '/^cpu /{print $9}' /proc/stat 2>/dev/null || echo 0; }
load() { cut -d' ' -f1 /proc/loadavg 2>/dev/null || echo "?"; }
steal0=$(steal)
load0=$(load)
started=$(date +%s)
# shellcheck disable=SC2086 # the skips and filters are words
run "$logs/0.log" $skips &
pids=$!
n=0
for group in "$@"; do
  n=$((n + 1))
  # shellcheck disable=SC2086
  run "$logs/$n.log" $group &
  pids="$pids $!"
done
rc=0
codes=""
for pid in $pids; do
  code=0
  wait "$pid" || code=$?
  codes="$codes $code"
  [ "$code" -eq 0 ] || rc=1
done
ended=$(date +%s)
echo "=== end-to-end tests, process 0 (every test but those of the others) ==="
cat "$logs/0.log"
n=0
for group in "$@"; do
  n=$((n + 1))
  echo "=== end-to-end tests, process $n ($group) ==="
  cat "$logs/$n.log"
done
echo "=== exit codes:$codes; $((ended - started)) s in all (logs in $logs) ==="
echo "=== the machine: $((($(steal) - steal0) / 100)) s of CPU stolen by the host; 1-minute load $load0 before, $(load) after ==="
exit $rc
