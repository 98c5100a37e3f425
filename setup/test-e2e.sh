#!/bin/sh
# The end-to-end tests in two processes at once, one test thread each: the embedded interpreter is
# one per process, and each scene's GL context belongs to the thread that made it, so the tests
# can share no process but two processes can run side by side. The arguments are the second
# process's filters (libtest's substring match); the first runs every other test (`--skip` for
# each), so every test runs once. Each process writes its own log, printed when both have ended;
# the script fails if either failed. `make test` builds the test binary first (`--no-run`), so
# neither process compiles. docs/testing.md has the split and what each side costs.
#
# usage: setup/test-e2e.sh FILTER...   (CARGO: the cargo to run, default `cargo`)
set -u
cargo=${CARGO:-cargo}
logs=$(mktemp -d "${TMPDIR:-/tmp}/flowbench-e2e.XXXXXX")
skips=""
for f in "$@"; do
  skips="$skips --skip $f"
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
started=$(date +%s)
# shellcheck disable=SC2086 # the skips are words
run "$logs/first.log" $skips &
first=$!
run "$logs/second.log" "$@" &
second=$!
rc_first=0
wait $first || rc_first=$?
rc_second=0
wait $second || rc_second=$?
ended=$(date +%s)
echo "=== end-to-end tests, first process (every test but: $*) ==="
cat "$logs/first.log"
echo "=== end-to-end tests, second process ($*) ==="
cat "$logs/second.log"
echo "=== first process: exit $rc_first; second: exit $rc_second; $((ended - started)) s in all (logs in $logs) ==="
[ "$rc_first" -eq 0 ] && [ "$rc_second" -eq 0 ]
