#!/usr/bin/env bash
# The Debian package: cpack -G DEB from the build tree (into the sandbox) gives a package whose
# Depends name the Debian libraries skl links and the Python the runtime needs, holding skl,
# skl-runtime, every man page and the three completion scripts. Unpacked into an empty root, its
# own skl (with its own skl-runtime, no persistent runtime from elsewhere) runs the demo, prints
# the completion the package installed, and its man pages render.
source "$(dirname "$0")/lib.sh"
BUILD=$(cd "$(dirname "$SKL")/.." && pwd)
[ -f "$BUILD/CPackConfig.cmake" ] || fail "no CPackConfig.cmake in $BUILD"
command -v dpkg-deb >/dev/null || fail "no dpkg-deb"
run cpack --config "$BUILD/CPackConfig.cmake" -G DEB -B "$SANDBOX/pkg"
[ "$RC" -eq 0 ] || fail "cpack failed: $OUT $ERR"
DEB=$(ls "$SANDBOX"/pkg/skl_*_amd64.deb) || fail "no package written: $(ls "$SANDBOX/pkg")"

DEPENDS=$(dpkg-deb -f "$DEB" Depends)
for dep in libgit2 libsimbody libsqlite3 libcurl libpython3 libseccomp libcpp-httplib python3-numpy python3-scipy; do
  contains "$DEPENDS" "$dep" "the package depends on $dep"
done
FILES=$(dpkg-deb -c "$DEB" | awk '{print $6}')
for f in ./usr/bin/skl ./usr/bin/skl-runtime ./usr/share/man/man1/skl.1 ./usr/share/man/man1/skl-teach.1 \
         ./usr/share/man/man1/skl-completion.1 ./usr/share/bash-completion/completions/skl \
         ./usr/share/zsh/vendor-completions/_skl ./usr/share/fish/vendor_completions.d/skl.fish; do
  grep -qx -- "$f" <<<"$FILES" || fail "the package lacks $f"
done
PAGES=$(grep -c '^./usr/share/man/man1/skl.*\.1$' <<<"$FILES")
equals "$PAGES" "$(ls "$SKL_SOURCE_DIR"/man/*.1 | wc -l)" "every man page is packaged"

ROOT="$SANDBOX/root"
dpkg -x "$DEB" "$ROOT"
PKG_SKL="$ROOT/usr/bin/skl"
run "$PKG_SKL" --version
contains "$OUT" "skl "
run "$PKG_SKL" completion bash
equals "$OUT" "$(cat "$ROOT/usr/share/bash-completion/completions/skl")" "the installed bash completion is the binary's"
# The packaged skl-runtime, not a persistent one started by the build tree's skl.
SKL_RUNTIME_DAEMON=0 run "$PKG_SKL" demo "$SANDBOX/demo"
[ "$RC" -eq 0 ] || fail "the packaged skl's demo failed: $ERR"
contains "$OUT" "accept place_next_to"
MANWIDTH=80 run man -l "$ROOT/usr/share/man/man1/skl-completion.1"
contains "$OUT" "completion script"
