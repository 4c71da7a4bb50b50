# The fuzz targets of tests/fuzz, briefly (docs/TESTING.md, "Fuzzing"): scripts/fuzz.sh builds
# them with clang in a build dir of their own and runs each for a few seconds. Every committed
# input of tests/fuzz/corpus/ (the inputs of crashes found and fixed among them) is replayed
# first; every fuzz_*.cpp must appear in the summary having executed runs, and none may crash.
source "$(dirname "$0")/lib.sh"

seconds=${SKL_FUZZ_SMOKE_SEC:-4}
# scripts/fuzz.sh's own build dir: a developer's fuzz build and this test's are one, and ccache
# (which sees paths relative to the build dir) serves a fresh one from the same entries.
build="$SKL_SOURCE_DIR/build-fuzz"
set +e
# A fixed seed: the smoke test mutates the same way on every run, so a finding shows as the same
# failure again, not as a test that fails now and then (scripts/fuzz.sh without it explores).
SKL_FUZZ_SEED=${SKL_FUZZ_SEED:-1} SKL_FUZZ_BUILD_DIR="$build" bash "$SKL_SOURCE_DIR/scripts/fuzz.sh" "$seconds" >"$SANDBOX/out" 2>"$SANDBOX/err"
rc=$?
set -e
cat "$SANDBOX/out"
if [ $rc -ne 0 ]; then
  tail -60 "$SANDBOX/err" >&2
  fail "scripts/fuzz.sh exited $rc"
fi

for src in "$SKL_SOURCE_DIR"/tests/fuzz/fuzz_*.cpp; do
  t=$(basename "$src" .cpp)
  t=${t#fuzz_}
  line=$(grep -E "^$t +runs" "$SANDBOX/out" | tail -1) || fail "no summary line for fuzz target '$t'"
  runs=$(awk '{print $3}' <<<"$line")
  crashes=$(awk '{print $NF}' <<<"$line")
  [[ "$runs" =~ ^[0-9]+$ ]] && [ "$runs" -gt 0 ] || fail "fuzz target '$t' executed no runs: $line"
  [ "$crashes" = 0 ] || fail "fuzz target '$t' crashed: $line"
  if [ -d "$SKL_SOURCE_DIR/tests/fuzz/corpus/$t" ]; then
    grep -q "INFO: seed corpus: files:" "$build/fuzz-$t.log" || fail "fuzz target '$t' read no corpus"
  fi
done
echo "ok: every fuzz target ran without a crash"
