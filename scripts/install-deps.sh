#!/usr/bin/env bash
# Installs every Debian package skl needs to build and test that is not installed yet.
# Idempotent: prints what it installs, or that nothing is missing. Uses sudo when not root.
#   scripts/install-deps.sh           what skl builds and tests with
#   scripts/install-deps.sh --bench   and the benchmark peers: bench/sim's (MuJoCo 2.2.2 with
#                                     qhull, Bullet 3.24) and bench/web's (civetweb); the benches
#                                     build them only when they are installed
set -euo pipefail

bench=0
case "${1:-}" in
  "") ;;
  --bench) bench=1 ;;
  *) echo "usage: scripts/install-deps.sh [--bench]" >&2; exit 2 ;;
esac

packages=(
  # build
  cmake ninja-build ccache g++ pkg-config
  # libraries
  libgit2-dev libsqlite3-dev nlohmann-json3-dev libcli11-dev libcurl4-openssl-dev libssl-dev
  # retrieval: the embedding matrix
  libeigen3-dev
  # simulator and pictures
  libsimbody-dev libpng-dev
  # the Python runtime: Debian's own python3, numpy, scipy, PIL; pybind11; seccomp
  python3-dev pybind11-dev python3-numpy python3-scipy python3-pil libseccomp-dev
  # skl serve: the HTTP server, three.js and highlight.js (compiled into skl), and the headless
  # browser its end-to-end tests drive (chromium-driver: WebDriver, for the teaching session)
  libcpp-httplib-dev libjs-three libjs-highlight.js chromium chromium-driver
  # tests
  googletest libgtest-dev git lighttpd man-db
  # the Debian package and its test (cpack -G DEB: dpkg-shlibdeps computes its Depends)
  dpkg-dev
  # skl test's JUnit output is validated against a schema (xmllint); TAP is parsed with perl's TAP::Parser
  libxml2-utils perl
  # scripts/fuzz.sh and its smoke test: clang 14, libFuzzer and the sanitizer runtimes (Debian keeps
  # them in libclang-rt-14-dev), llvm-symbolizer (llvm-14) for readable stacks. scripts/run.sh
  # sanitize uses g++'s libasan and libubsan, which come with g++.
  clang-14 libclang-rt-14-dev llvm-14
)

if [ "$bench" = 1 ]; then packages+=(libmujoco-dev libqhull-dev libbullet-dev libcivetweb-dev); fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present" >&2
  exit 0
fi

sudo=()
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "error: not root and sudo is missing; install: ${missing[*]}" >&2; exit 3; }
  sudo=(sudo)
fi

echo "install-deps: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -qq >&2 || echo "install-deps: apt-get update failed; trying the cached lists" >&2
"${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
