#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz (clang 14, ASan + UBSan, in their own build dir) and
# runs each for SECONDS (default 60) on a corpus seeded from the tests. Prints per target the runs
# executed, coverage (edges) and features, and crashes found; exits 1 when any target crashed.
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]      e.g. scripts/fuzz.sh 30 scene task
#
# Environment: SKL_FUZZ_BUILD_DIR (default build-fuzz), SKL_FUZZ_RUNS (stop each target after this
# many runs instead, for a smoke test), SKL_FUZZ_SEED (libFuzzer's -seed), SKL_FUZZ_CXX (default clang++-14).
# The corpus libFuzzer grows lives in BUILD/fuzz-corpus/<target>/ and is kept between runs; crash
# inputs go to BUILD/fuzz-crashes/<target>/. The committed inputs of tests/fuzz/corpus/<target>/
# (hand-made seeds and the inputs of crashes found and fixed) are run first, every time.
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${1:-60}
shift || true
case "$seconds" in '' | *[!0-9]*) echo "usage: scripts/fuzz.sh [SECONDS] [TARGET...]" >&2; exit 2 ;; esac

bash scripts/install-deps.sh
build=${SKL_FUZZ_BUILD_DIR:-build-fuzz}
cxx=${SKL_FUZZ_CXX:-clang++-14}
jobs=$(nproc 2>/dev/null || echo 2)
# One ccache entry per source whatever the build dir (this one, the smoke test's under build/).
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD} CCACHE_NOHASHDIR=${CCACHE_NOHASHDIR:-1}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER="$cxx" -DSKL_FUZZ=ON >&2
cmake --build "$build" -j "$jobs" --target skl_fuzz >&2

targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for exe in "$build"/fuzz/fuzz_*; do targets+=("$(basename "$exe" | sed 's/^fuzz_//')"); done
fi

seeds="$build/fuzz-seeds"
rm -rf "$seeds"
/usr/bin/python3 tests/fuzz/seeds.py . "$seeds"

# Leaks are reported too: a reader that leaks on hostile input is a reader skl runs for hours in
# a server. abort_on_error gives every finding one exit path; UBSan findings are fatal by build.
export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1:allocator_may_return_null=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

failed=0
summary=()
for t in "${targets[@]}"; do
  exe="$build/fuzz/fuzz_$t"
  [ -x "$exe" ] || { echo "error: no fuzz target '$t' (looked for $exe)" >&2; exit 2; }
  corpus="$build/fuzz-corpus/$t" crashes="$build/fuzz-crashes/$t"
  mkdir -p "$corpus" "$crashes" "$seeds/$t"
  inputs=("$corpus" "$seeds/$t")
  [ -d "tests/fuzz/corpus/$t" ] && inputs+=("tests/fuzz/corpus/$t")
  limit=(-max_total_time="$seconds")
  [ -n "${SKL_FUZZ_RUNS:-}" ] && limit=(-runs="$SKL_FUZZ_RUNS")
  # A fixed seed (the smoke test's) makes the mutations the same on every run.
  [ -n "${SKL_FUZZ_SEED:-}" ] && limit+=(-seed="$SKL_FUZZ_SEED")
  log="$build/fuzz-$t.log"
  echo "fuzz: $t for ${SKL_FUZZ_RUNS:+$SKL_FUZZ_RUNS runs}${SKL_FUZZ_RUNS:-$seconds s}" >&2
  set +e
  "$exe" "${limit[@]}" -timeout=20 -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 \
    -artifact_prefix="$crashes/" "${inputs[@]}" >"$log" 2>&1
  rc=$?
  set -e
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  last=$(grep -E '^#[0-9]+' "$log" | tail -1 || true)
  cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")
  ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$last")
  corp=$(sed -n 's/.* corp: \([0-9]*\).*/\1/p' <<<"$last")
  # libFuzzer stops at the first crash, timeout, leak or out-of-memory and writes its input.
  crash=$(grep -c 'Test unit written to' "$log" || true)
  if [ "$rc" -ne 0 ] && [ "${crash:-0}" -eq 0 ]; then crash=1; fi
  line=$(printf '%-15s runs %10s  cov %6s  ft %7s  corpus %6s  crashes %s' "$t" "${runs:-?}" "${cov:-?}" "${ft:-?}" \
    "${corp:-?}" "$crash")
  summary+=("$line")
  echo "$line"
  if [ "$rc" -ne 0 ]; then
    failed=1
    echo "fuzz: $t found a problem; the log is $log, the input in $crashes/:" >&2
    grep -E 'ERROR|SUMMARY|property broken|deadly signal|Test unit written|#[0-9]+ 0x' "$log" | head -30 >&2
  fi
done

echo "---"
printf '%s\n' "${summary[@]}"
[ "$failed" -eq 0 ] && echo "fuzz: no crashes in ${#targets[@]} targets" || echo "fuzz: crashes found (see above)"
exit "$failed"
