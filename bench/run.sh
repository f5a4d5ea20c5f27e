#!/usr/bin/env bash
# bench/run.sh BUILD_DIR: run every benchmark binary BUILD_DIR/bin/bench_* in turn, each with
# its default options, and fail if any fails. BENCH_FILTER=REGEX selects binaries by name.
# Results are printed; each benchmark reports its ratio against a baseline from the same run.
set -uo pipefail
build="${1:?usage: bench/run.sh BUILD_DIR}"
shift
filter="${BENCH_FILTER:-.}"
rc=0; n=0
for b in "$build"/bin/bench_*; do
  [ -x "$b" ] && [ -f "$b" ] || continue
  name=$(basename "$b")
  [[ "$name" =~ $filter ]] || continue
  n=$((n + 1))
  echo "== $name"
  "$b" || { echo "bench/run.sh: $name failed ($?)" >&2; rc=1; }
done
[ "$n" -gt 0 ] || { echo "bench/run.sh: no bench_* binaries in $build/bin (build first: ./vdcbus build)" >&2; exit 1; }
exit $rc
