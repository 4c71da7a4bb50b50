#!/usr/bin/env bash
# The two commands of the README:
#   scripts/run.sh demo   install what is missing, build, and run skl's main job on its defaults
#   scripts/run.sh test   install what is missing, build, and run the whole test suite
set -euo pipefail
cd "$(dirname "$0")/.."

what=${1:-demo}
case "$what" in demo | test | build) ;; *) echo "usage: scripts/run.sh demo|test|build" >&2; exit 2 ;; esac

bash scripts/install-deps.sh
build=${SKL_BUILD_DIR:-build}
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSKL_WERROR=ON >&2
cmake --build "$build" -j "$jobs" >&2

case "$what" in
  build) echo "built $build/cli/skl" >&2 ;;
  demo) exec "$build/cli/skl" demo ;;
  test) cd "$build" && exec ctest --output-on-failure -j "$jobs" --timeout 900 ;;
esac
