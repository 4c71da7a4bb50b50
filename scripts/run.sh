#!/usr/bin/env bash
# The two commands of the README:
#   scripts/run.sh demo   install what is missing, build, and run skl's main job on its defaults
#   scripts/run.sh test   install what is missing, build, and run the whole test suite
# and for developers:
#   scripts/run.sh sanitize   the unit tests built with ASan + UBSan (own build dir), run (docs/TESTING.md)
set -euo pipefail
cd "$(dirname "$0")/.."

what=${1:-demo}
case "$what" in demo | test | build | sanitize) ;; *) echo "usage: scripts/run.sh demo|test|build|sanitize" >&2; exit 2 ;; esac

bash scripts/install-deps.sh
if [ "$what" = sanitize ]; then
  build=${SKL_SANITIZE_BUILD_DIR:-build-sanitize}
  jobs=$(nproc 2>/dev/null || echo 2)
  # Without -Werror: with -fsanitize, g++ 12 warns falsely in Simbody's headers (-Warray-bounds on
  # Rotation's rows); the normal build is the one kept warning-free.
  cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSKL_WERROR=OFF -DSKL_SANITIZE=ON >&2
  cmake --build "$build" -j "$jobs" --target skl_unit_tests >&2
  # Every finding fails the test that caused it (the build makes UBSan fatal). LeakSanitizer is on.
  # skl-runtime, which runs with a trimmed environment, compiles in its own (runtime/zygote.cpp).
  export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1}
  export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
  cd "$build"
  # The unit tests only (skl and skl-runtime are built too, sanitized, for the tests that start them);
  # the end-to-end tests are scripts/run.sh test's.
  exec ctest --output-on-failure -j "$jobs" --timeout 900 -E '^e2e\.'
fi
build=${SKL_BUILD_DIR:-build}
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSKL_WERROR=ON >&2
if [ "$what" = demo ]; then
  # The demo needs skl and skl-runtime only: the tests and their tools are left for 'test'.
  cmake --build "$build" -j "$jobs" --target skl skl-runtime >&2
else
  cmake --build "$build" -j "$jobs" >&2
fi

case "$what" in
  build) echo "built $build/cli/skl" >&2 ;;
  demo) exec "$build/cli/skl" demo ;;
  test) cd "$build" && exec ctest --output-on-failure -j "$jobs" --timeout 900 ;;
esac
