# Bad input (issue 2, SPEC §3): every mistake a user can make is a git-style error — "error: …"
# on stderr, lowercase, the name quoted, usually a "hint: …" — exit code 2, and nothing changed:
# refs, objects reachable from them, the working tree and the index.
source "$(dirname "$0")/lib.sh"
new_repo

write_skill ../foo.py foo
expect_ok skl propose foo --header ../foo.py
write_skill ../foo2.py foo "    return 2"
expect_ok skl edit foo --file ../foo2.py -m "a body"

# bad CMD...: exit 2, one git-style error, nothing on stdout, nothing changed.
bad() {
  snapshot_repo
  local dump status
  dump=$("$SKL" index dump)
  status=$(git status --porcelain --untracked-files=all)
  expect_rc 2 skl "$@"
  case $ERR in
    error:\ [a-z0-9\'\"]*) ;;
    *) echo "$ERR" >&2; fail "'skl $*': stderr does not start with a lowercase 'error: ' line" ;;
  esac
  [ "$(grep -c '^error: ' <<<"$ERR")" -eq 1 ] || fail "'skl $*': more than one error line: $ERR"
  if grep -v '^error: \|^hint: ' <<<"$ERR" | grep -q .; then fail "'skl $*': stray stderr lines: $ERR"; fi
  [ -z "$OUT" ] || fail "'skl $*' printed on stdout: $OUT"
  same_repo
  equals "$("$SKL" index dump)" "$dump" "index after 'skl $*'"
  equals "$(git status --porcelain --untracked-files=all)" "$status" "working tree after 'skl $*'"
}
with_hint() { contains "$ERR" "hint: " "stderr of the last command"; }

# ---- invalid skill names ------------------------------------------------------------------------

long=$(printf 'a%.0s' $(seq 1 200))
write_skill ../any.py any
for name in 2bad has-dash class "" "$long"; do
  bad propose "$name" --header ../any.py
  m=$(head -1 <<<"$ERR")
  bad edit "$name" --file ../any.py
  equals "$(head -1 <<<"$ERR")" "$m" "edit and propose reject '$name' alike"
  bad mv "$name" other
  bad mv foo "$name"
  bad rm "$name"
  bad show "$name"
  bad show "$name@1"
  bad log "$name"
  case $name in
    "") contains "$m" "error: a skill name must not be empty" ;;
    "$long") contains "$m" "error: skill name '$long' is longer than 100 characters" ;;
    class) contains "$m" "error: invalid skill name 'class': it is a Python keyword" ;;
    *) contains "$m" "error: invalid skill name '$name'" ;;
  esac
  with_hint
done
bad show has-dash@1
contains "$ERR" "invalid skill name 'has-dash'"

# ---- unknown revisions and skills ---------------------------------------------------------------

bad show foo@deadbeef
contains "$ERR" "error: unknown revision 'deadbeef'"
with_hint
bad show foo@99
contains "$ERR" "error: skill 'foo' has 1 version; there is no version 99"
with_hint
bad show foo@nosuchbranch
contains "$ERR" "error: unknown revision 'nosuchbranch'"
bad show foo@
contains "$ERR" "error: empty revision in 'foo@'"
bad show "foo@HEAD^{tree}"
contains "$ERR" "is not a commit"
bad show "foo@$(git rev-list --max-parents=0 HEAD)"
contains "$ERR" "error: skill 'foo' did not exist at"
bad diff foo@1 foo@7
contains "$ERR" "there is no version 7"
bad revert foo@deadbeef
contains "$ERR" "error: unknown revision 'deadbeef'"
for args in "show nosuch" "show nosuch@1" "edit nosuch --file ../any.py" "mv nosuch other" "rm nosuch" \
  "log nosuch" "diff nosuch@1 nosuch@2" "revert nosuch"; do
  # shellcheck disable=SC2086
  bad $args
  contains "$ERR" "error: no skill named 'nosuch'"
  with_hint
done
bad switch nosuch
contains "$ERR" "error: no branch named 'nosuch'"
bad log --branch nosuch
contains "$ERR" "error: no branch named 'nosuch'"
bad merge nosuch
contains "$ERR" "error: unknown revision 'nosuch'"
bad log --event nope
contains "$ERR" "error: unknown event kind 'nope'"
contains "$ERR" "hint: use one of: init, propose"

# ---- bad source files -------------------------------------------------------------------------------

printf '"""A docstring but no function."""\nx = 1\n' >../nodef.py
printf 'def newskill(a):\n    return a\n' >../nodoc.py
mkdir -p ../a_directory
bad propose newskill --header ../nodef.py
contains "$ERR" "error: no top-level 'def newskill(' in the source"
with_hint
bad propose newskill --header ../nodoc.py
contains "$ERR" "error: the header of 'newskill' has no docstring"
with_hint
bad propose newskill --header ../missing.py
contains "$ERR" "error: cannot read '../missing.py'"
bad propose newskill --header ../a_directory
contains "$ERR" "error: '../a_directory' is a directory, not a file"
bad edit foo --file ../nodef.py
contains "$ERR" "error: no top-level 'def foo(' in the source"
bad edit foo --file ../missing.py
contains "$ERR" "error: cannot read '../missing.py'"
bad edit foo --file ../a_directory
contains "$ERR" "is a directory"
bad propose foo --header ../foo.py
contains "$ERR" "error: a skill named 'foo' already exists"
with_hint

# ---- unknown commands and options, init into a repository ---------------------------------------

bad bogus
contains "$ERR" "error: unknown command 'bogus'"
with_hint
bad -C . bogus
contains "$ERR" "error: unknown command 'bogus'"
bad log --bogus
contains "$ERR" "error: unknown option '--bogus'"
contains "$ERR" "hint: see 'skl log --help'"
bad --bogus log
contains "$ERR" "error: unknown option '--bogus'"
bad show foo extra
contains "$ERR" "error: unexpected argument 'extra'"
bad log -n many
bad
contains "$ERR" "error: no command given"
bad init .
contains "$ERR" "already holds a git repository"
with_hint
bad init "$SANDBOX/repo"
contains "$ERR" "already holds a git repository"
touch ../a_file
bad init ../a_file
contains "$ERR" "exists and is not a directory"

# ---- a task record with a wrong type, committed with plain git -----------------------------------

foo_id=$(skl show foo --json | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
task=tasks/tk-00000000000000b5.json
git switch -q -c bad_task
mkdir -p tasks
/usr/bin/python3 - "$foo_id" "$task" <<'EOF'
import json, sys
t = {"format_version": 1, "id": "tk-00000000000000b5", "skill": sys.argv[1], "instruction": 5,
     "scene": {"format_version": 1, "objects": []}, "code": "foo(1, 2)\n"}
open(sys.argv[2], "w").write(json.dumps(t, sort_keys=True, indent=2) + "\n")
EOF
git add "$task"
git commit -q -m "a task written by hand"
# Back on main through skl (which records the plain-git commit in its op log).
expect_ok skl switch main

expect_rc 1 skl fsck
contains "$OUT" "problem: $task: \$.instruction: expected a string, got integer (at bad_task)"
contains "$OUT" "1 problem(s) found"

bad merge bad_task
contains "$ERR" "error: $task: \$.instruction: expected a string, got integer"
[ ! -e "$task" ] || fail "the refused merge left $task in the working tree"
# A merge that is not a fast-forward checks the records it brings in too.
write_skill ../foo3.py foo "    return 3"
expect_ok skl edit foo --file ../foo3.py
bad merge bad_task
contains "$ERR" "error: $task: \$.instruction: expected a string, got integer"
[ ! -e "$task" ] || fail "the refused merge left $task in the working tree"
[ ! -e .git/skl/merge.json ] || fail "the refused merge left a merge in progress"

# skl pull of a branch holding the bad record: the same refusal. The fetch that comes first
# may update the remote-tracking branch (as git's does), so fetch once beforehand; then the
# refused pull must change nothing at all.
if "$SKL" pull --help 2>/dev/null | grep -q "^Usage: .*pull"; then
  git clone -q --bare "$SANDBOX/repo" "$SANDBOX/upstream.git"
  git -C "$SANDBOX/upstream.git" update-ref refs/heads/main refs/heads/bad_task
  expect_ok skl remote add upstream "$SANDBOX/upstream.git"
  expect_ok skl fetch upstream
  bad pull upstream main
  contains "$ERR" "$task: \$.instruction: expected a string, got integer"
  [ ! -e "$task" ] || fail "the refused pull left $task in the working tree"
  [ ! -e .git/skl/merge.json ] || fail "the refused pull left a merge in progress"
else
  echo "skip: skl pull does not exist yet"
fi

# ---- garbage in the index file ------------------------------------------------------------------

expect_ok skl index rebuild
expect_ok skl index dump
fresh=$OUT
expect_ok skl log --oneline
log_before=$OUT
# The whole file, then only its header.
head -c 8192 /dev/urandom >.git/skl/index.db
rm -f .git/skl/index.db-wal .git/skl/index.db-shm
expect_ok skl log --oneline
equals "$OUT" "$log_before" "skl log with a garbage index"
contains "$ERR" "warning: the index was unreadable"
contains "$ERR" "it was rebuilt from history"
expect_ok skl index dump
equals "$OUT" "$fresh" "index rebuilt after garbage"
not_contains "$ERR" "warning:"
printf 'this is not an sqlite header at all' | dd of=.git/skl/index.db conv=notrunc status=none
expect_ok skl status
contains "$ERR" "warning: the index was unreadable"
contains "$OUT" "foo"
expect_ok skl index dump
equals "$OUT" "$fresh" "index rebuilt after a garbage header"
# Garbage inside the pages of one table, the file header intact: the damage shows only when a
# query reads that table, after the index was opened and found up to date.
expect_ok skl index rebuild
pages=$(/usr/bin/python3 -c '
import sqlite3, sys
c = sqlite3.connect("file:" + sys.argv[1] + "?immutable=1", uri=True)
print(" ".join(str(p) for (p,) in c.execute("SELECT pageno FROM dbstat WHERE name IN (\x27commits\x27, \x27reach\x27)")))
' .git/skl/index.db)
[ -n "$pages" ] || fail "no pages found for the commits table"
for p in $pages; do
  head -c 4096 /dev/urandom | dd of=.git/skl/index.db bs=4096 seek=$((p - 1)) conv=notrunc status=none
done
# A query that meets the damage (update() alone does not read those pages) rebuilds the index
# from history, says so, and answers as before.
expect_ok skl log --oneline
equals "$OUT" "$log_before" "skl log over a damaged index"
contains "$ERR" "warning: the index was unreadable"
expect_ok skl index dump
equals "$OUT" "$fresh" "index rebuilt after garbage in a table"

# An empty file and a missing one are no problem either.
: >.git/skl/index.db
expect_ok skl index dump
equals "$OUT" "$fresh" "index from an empty file"
rm -f .git/skl/index.db*
expect_ok skl index dump
equals "$OUT" "$fresh" "index from a deleted file"

# ---- directories that are not skl repositories --------------------------------------------------

mkdir "$SANDBOX/empty"
git init -q "$SANDBOX/plain"
git -C "$SANDBOX/plain" commit -q --allow-empty -m "plain commit"
git init -q "$SANDBOX/unborn"
git init -q --bare "$SANDBOX/bare.git"
# The sandbox may sit inside some other git repository (a build tree in a checkout): then the
# empty directory is inside that one, which is not a skl repository either.
enclosing=$(cd "$SANDBOX" && git rev-parse --show-toplevel 2>/dev/null || true)
for d in empty plain unborn bare.git; do
  before=$(cd "$SANDBOX/$d" && find . | sort && { git for-each-ref 2>/dev/null || true; })
  for args in "status" "log" "show foo" "edit foo --file $SANDBOX/foo2.py" "propose foo --header $SANDBOX/foo.py" \
    "index rebuild" "fsck" "undo"; do
    # shellcheck disable=SC2086
    expect_rc 2 skl -C "$SANDBOX/$d" $args
    case $d in
      empty)
        if [ -z "$enclosing" ]; then contains "$ERR" "error: not a skl repository (or any parent directory): $SANDBOX/empty"
        else contains "$ERR" "not a skl repository"; fi
        ;;
      plain) contains "$ERR" "is a git repository but not a skl repository (no skl.json at HEAD)" ;;
      unborn) contains "$ERR" "is a git repository without commits, not a skl repository" ;;
      bare.git) contains "$ERR" "is a bare git repository" ;;
    esac
    contains "$ERR" "hint: "
    [ -z "$OUT" ] || fail "'skl $args' in $d printed on stdout"
  done
  equals "$(cd "$SANDBOX/$d" && find . | sort && { git for-each-ref 2>/dev/null || true; })" "$before" "$d after skl commands"
done

# After all this the repository is sound: the bad task on bad_task is its only problem.
expect_rc 1 skl fsck
contains "$OUT" "1 problem(s) found"
echo ok
