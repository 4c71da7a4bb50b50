# The documentation follows the binary: every subcommand `skl --help` lists, and every nested one
# (op log, index rebuild, remote add …), prints a usage; its man page man/skl-CMD.1 exists, has the
# sections of a man page and renders without warnings; every option its --help shows appears in
# that page; skl.1, README.md and cli/README.md name every command; no page is left for a command
# that is gone. All problems are listed before the test fails.
source "$(dirname "$0")/lib.sh"

MAN_DIR="$SKL_SOURCE_DIR/man"
problems=()
problem() { problems+=("$*"); }

if command -v groff >/dev/null 2>&1; then
  # Warnings go to stderr; -z discards the output itself.
  render_warnings() { groff -man -Tutf8 -ww -z "$1" 2>&1; }
elif command -v man >/dev/null 2>&1; then
  render_warnings() { MANWIDTH=80 man --warnings -l "$1" 2>&1 >/dev/null; }
else
  fail "neither groff nor man is installed (scripts/install-deps.sh installs man-db)"
fi

# The names listed under "Subcommands:" in a --help text (an alias after a comma is dropped).
subcommands_of() {
  awk '/^Subcommands:/ { on = 1; next } on && /^$/ { on = 0 } on && /^  [a-z]/ { sub(/,$/, "", $1); print $1 }' <<<"$1"
}

# The options of a --help text, one per line (-h, --help, -C, -n, --max-count …): the first
# column of the "Options:" section.
options_of() {
  awk '/^Options:/ { on = 1; next } on && /^[A-Z][a-z]*:/ { on = 0 } on && /^  -/ {
         n = split($1, names, ","); for (i = 1; i <= n; i++) print names[i] }' <<<"$1"
}

# A man page's source as plain text: \- becomes -, font changes and \& disappear.
page_text() {
  sed -e 's/\\-/-/g' -e 's/\\f[BIRP]//g' -e 's/\\f(..//g' -e 's/\\&//g' -e 's/\\e/\\/g' "$1"
}

# mentions WORD TEXT: WORD appears in TEXT, not as part of a longer option or word.
mentions() {
  local word=$1 text=$2
  grep -qE -- "(^|[^A-Za-z0-9_-])$(sed 's/[.[\*^$]/\\&/g' <<<"$word")([^A-Za-z0-9_-]|$)" <<<"$text"
}

check_page() { # check_page PAGE: exists, renders cleanly, has the sections
  local page=$1 name
  name=$(basename "$page" .1)
  if [ ! -f "$page" ]; then
    problem "man/$name.1 is missing"
    return 0
  fi
  local warnings
  warnings=$(render_warnings "$page")
  [ -z "$warnings" ] || problem "man/$name.1 renders with warnings: $warnings"
  grep -q "^\.TH $(tr '[:lower:]' '[:upper:]' <<<"$name") 1 " "$page" || problem "man/$name.1: no '.TH ${name^^} 1' line"
  local section
  for section in NAME SYNOPSIS DESCRIPTION OPTIONS "EXIT STATUS" EXAMPLES "SEE ALSO"; do
    grep -qE "^\.SH \"?$section\"?$" "$page" || problem "man/$name.1: no $section section"
  done
  return 0
}

# check_command WORDS...: `skl WORDS --help` works and the page of its top-level command shows
# every option; recurses into nested subcommands.
check_command() {
  local path="$*" top=$1
  run skl "$@" --help
  if [ "$RC" -ne 0 ]; then
    problem "'skl $path --help' exited $RC: $ERR"
    return 0
  fi
  local help=$OUT
  case "$help" in
    *"Usage: skl $path"*) ;;
    *) problem "'skl $path --help' prints no 'Usage: skl $path' line" ;;
  esac
  local page="$MAN_DIR/skl-$top.1"
  [ -f "$page" ] || return 0  # reported by check_page
  local text opt
  text=$(page_text "$page")
  if [ $# -gt 1 ]; then
    mentions "${!#}" "$text" || problem "man/skl-$top.1 does not mention the subcommand '$path'"
  fi
  while read -r opt; do
    [ -n "$opt" ] || continue
    mentions "$opt" "$text" || problem "man/skl-$top.1 does not mention $opt (shown by 'skl $path --help')"
  done < <(options_of "$help")
  local sub
  while read -r sub; do
    if [ -n "$sub" ]; then check_command "$@" "$sub"; fi
  done < <(subcommands_of "$help")
  return 0
}

expect_ok skl --help
top_help=$OUT
mapfile -t commands < <(subcommands_of "$top_help")
[ ${#commands[@]} -ge 20 ] || fail "'skl --help' lists only ${#commands[@]} subcommands: ${commands[*]}"

# skl.1: the global options and every command.
check_page "$MAN_DIR/skl.1"
skl_text=$(page_text "$MAN_DIR/skl.1")
while read -r opt; do
  mentions "$opt" "$skl_text" || problem "man/skl.1 does not mention $opt (shown by 'skl --help')"
done < <(options_of "$top_help")
for word in GIT_AUTHOR_NAME GIT_AUTHOR_EMAIL VISUAL EDITOR NO_COLOR SKL_LOCK_TIMEOUT_MS \
  .git/skl/index.db .git/skl/lock .git/skl/merge.json .git/skl/workdir refs/skl/ops; do
  mentions "$word" "$skl_text" || problem "man/skl.1 does not mention $word"
done

for cmd in "${commands[@]}"; do
  check_page "$MAN_DIR/skl-$cmd.1"
  check_command "$cmd"
  mentions "skl-$cmd" "$skl_text" || problem "man/skl.1 does not list skl-$cmd"
done

# No page for a command that does not exist.
for page in "$MAN_DIR"/skl-*.1; do
  name=$(basename "$page" .1)
  found=
  for cmd in "${commands[@]}"; do
    if [ "$name" = "skl-$cmd" ]; then found=1; fi
  done
  [ -n "$found" ] || problem "man/$name.1 documents a command 'skl --help' does not list"
done

# The READMEs name every command.
for readme in README.md cli/README.md; do
  file="$SKL_SOURCE_DIR/$readme"
  if [ ! -f "$file" ]; then
    # The top-level README may not be written yet; cli/README.md holds the recipe.
    if [ "$readme" != README.md ]; then problem "$readme is missing"; fi
    continue
  fi
  text=$(cat "$file")
  for cmd in "${commands[@]}"; do
    grep -qE -- "skl $cmd([^A-Za-z0-9_-]|$)" <<<"$text" || problem "$readme does not mention 'skl $cmd'"
  done
done

if [ ${#problems[@]} -gt 0 ]; then
  printf 'problem: %s\n' "${problems[@]}" >&2
  fail "${#problems[@]} documentation problem(s)"
fi
echo ok
