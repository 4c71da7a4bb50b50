# Concurrency (issue 2): writers are serialised by the writer lock and refs move by
# compare-and-swap, so concurrent skl processes never lose an update. Different skills: every
# edit lands. The same skill: each edit either lands or is refused with a "retry" error (exit 1)
# and commits nothing. An edit whose skill changed while $EDITOR was open is refused, the other
# edit stays, and the text the user typed is kept where the hint says.
source "$(dirname "$0")/lib.sh"
new_repo

EDITS=${SKL_CONCURRENCY_EDITS:-100}

for s in alpha beta gamma foo; do
  write_skill "../$s.py" "$s"
  expect_ok skl propose "$s" --header "../$s.py"
done

count_events() { skl log --event edit --json | /usr/bin/python3 -c 'import json,sys; print(len(json.load(sys.stdin)))'; }
# load_log: BY_SUBJECT[subject] = full commit id, for every event `skl log` shows.
declare -A BY_SUBJECT
load_log() {
  BY_SUBJECT=()
  local c s
  while IFS=$'\t' read -r c s; do BY_SUBJECT[$s]=$c; done < <(skl log --json |
    /usr/bin/python3 -c 'import json,sys; [print(r["commit"] + "\t" + r["subject"]) for r in json.load(sys.stdin)]')
}
# check_acked TAG I SKILL: edit I of writer TAG printed "[short] edit SKILL: TAG I"; the event is in
# skl log under that id and its commit holds that writer's text.
check_acked() {
  local tag=$1 i=$2 skill=$3 line c
  line=$(head -1 "$SANDBOX/$tag/$i.out")
  [[ $line =~ ^\[([0-9a-f]{7})\]\ edit\ $skill:\ $tag\ $i$ ]] || fail "writer $tag edit $i printed '$line'"
  c=${BY_SUBJECT["edit $skill: $tag $i"]:-}
  [ -n "$c" ] || fail "acknowledged edit $i of writer $tag (${BASH_REMATCH[1]}) is not in skl log"
  equals "${c:0:7}" "${BASH_REMATCH[1]}" "commit of writer $tag edit $i"
  equals "$(git show "$c:skills/$skill.py")" "$(cat "$SANDBOX/$tag/$i.py")" "source of $c"
}

# An $EDITOR that takes a moment (as a person does) and then writes the text named by $EDIT_SRC:
# the skill can change between the moment skl read it and the moment it commits.
cat >"$SANDBOX/editor.sh" <<'EOF'
#!/bin/sh
sleep 0.03
cat "$EDIT_SRC" >"$1"
EOF
chmod +x "$SANDBOX/editor.sh"

# writer SKILL TAG N [editor]: N edits of SKILL (with --file, or through $EDITOR); the exit code
# of each in $SANDBOX/TAG.log ("<i> <rc>"), its output in $SANDBOX/TAG/<i>.out and .err.
writer() {
  local skill=$1 tag=$2 n=$3 mode=${4:-file} i rc
  mkdir -p "$SANDBOX/$tag"
  for i in $(seq 1 "$n"); do
    write_skill "$SANDBOX/$tag/$i.py" "$skill" "    return '$tag-$i'"
    set +e
    if [ "$mode" = editor ]; then
      EDITOR="$SANDBOX/editor.sh" EDIT_SRC="$SANDBOX/$tag/$i.py" "$SKL" edit "$skill" -m "$tag $i" \
        >"$SANDBOX/$tag/$i.out" 2>"$SANDBOX/$tag/$i.err"
    else
      "$SKL" edit "$skill" --file "$SANDBOX/$tag/$i.py" -m "$tag $i" >"$SANDBOX/$tag/$i.out" 2>"$SANDBOX/$tag/$i.err"
    fi
    rc=$?
    set -e
    echo "$i $rc" >>"$SANDBOX/$tag.log"
  done
}

# ---- two writers, different skills: 2 × EDITS events, none lost ----------------------------------

before=$(count_events)
writer alpha A "$EDITS" &
pa=$!
writer beta B "$EDITS" &
pb=$!
# A reader at the same time: every `skl log` works while the writers commit.
reads=0
while kill -0 "$pa" 2>/dev/null || kill -0 "$pb" 2>/dev/null; do
  expect_ok skl log --oneline -n 3
  reads=$((reads + 1))
done
wait "$pa"
wait "$pb"
echo "$reads concurrent reads"

for tag in A B; do
  skill=$([ $tag = A ] && echo alpha || echo beta)
  equals "$(wc -l <"$SANDBOX/$tag.log")" "$EDITS" "edits run by writer $tag"
  bad=$(awk '$2 != 0' "$SANDBOX/$tag.log")
  if [ -n "$bad" ]; then
    i=$(echo "$bad" | head -1 | cut -d' ' -f1)
    cat "$SANDBOX/$tag/$i.err" >&2
    fail "writer $tag: edits of a skill nobody else writes failed: $(echo "$bad" | tr '\n' ' ')"
  fi
done
equals "$(count_events)" "$((before + 2 * EDITS))" "edit events after two writers"

# Every acknowledged commit is in the log and holds its own writer's text.
load_log
for tag in A B; do
  skill=$([ $tag = A ] && echo alpha || echo beta)
  for i in $(seq 1 "$EDITS"); do check_acked $tag "$i" "$skill"; done
done
# The branch is one line of history: each edit built on the one before it.
equals "$(git rev-list --merges HEAD | wc -l)" "0" "merge commits"
equals "$(git show HEAD:skills/alpha.py)" "$(cat "$SANDBOX/A/$EDITS.py")" "alpha at the end"
equals "$(git show HEAD:skills/beta.py)" "$(cat "$SANDBOX/B/$EDITS.py")" "beta at the end"

# ---- two writers, the same skill: each edit lands or is refused with "retry" ---------------------

SAME=${SKL_CONCURRENCY_SAME:-40}
before=$(count_events)
writer gamma C "$SAME" editor &
pc=$!
writer gamma D "$SAME" editor &
pd=$!
wait "$pc"
wait "$pd"
successes=0 refusals=0
load_log
history=$(git log --format= -p -- skills/gamma.py)
for tag in C D; do
  for i in $(seq 1 "$SAME"); do
    rc=$(awk -v i="$i" '$1 == i { print $2 }' "$SANDBOX/$tag.log")
    err=$(cat "$SANDBOX/$tag/$i.err")
    case $rc in
      0)
        successes=$((successes + 1))
        check_acked $tag "$i" gamma
        ;;
      1)
        refusals=$((refusals + 1))
        contains "$err" "error: skill 'gamma' was changed by another operation" "stderr of refused edit $tag $i"
        contains "$err" "retry" "stderr of refused edit $tag $i"
        [ -z "$(cat "$SANDBOX/$tag/$i.out")" ] || fail "refused edit $tag $i printed on stdout"
        # It committed nothing: its text is nowhere in the history, but kept where the hint says.
        not_contains "$history" "return '$tag-$i'" "history of gamma"
        kept=$(sed -n 's/.*your text is kept in \(.*\)$/\1/p' <<<"$err")
        equals "$(cat "$kept")" "$(cat "$SANDBOX/$tag/$i.py")" "text kept for refused edit $tag $i"
        ;;
      *)
        echo "$err" >&2
        fail "writer $tag edit $i exited $rc (expected 0, or 1 with a retry error)"
        ;;
    esac
  done
done
echo "same skill: $successes edits landed, $refusals refused with retry"
equals "$(count_events)" "$((before + successes))" "edit events after two writers of one skill"

# ---- deterministic lost update: the skill changes while $EDITOR is open ---------------------------

cat >"$SANDBOX/waiting_editor.sh" <<EOF
#!/bin/sh
# Signals that it is open, waits for the test, then "types" a new body.
touch "$SANDBOX/editor_open"
while [ ! -e "$SANDBOX/editor_go" ]; do sleep 0.01; done
sed -i 's/    pass/    return "typed by hand"/' "\$1"
EOF
chmod +x "$SANDBOX/waiting_editor.sh"

before=$(count_events)
EDITOR="$SANDBOX/waiting_editor.sh" "$SKL" edit foo -m "by hand" >"$SANDBOX/slow.out" 2>"$SANDBOX/slow.err" &
pslow=$!
for _ in $(seq 1 3000); do
  [ -e "$SANDBOX/editor_open" ] && break
  kill -0 "$pslow" 2>/dev/null || break
  sleep 0.01
done
[ -e "$SANDBOX/editor_open" ] || { cat "$SANDBOX/slow.err" >&2; fail "the editor never started"; }

# Meanwhile another process commits an edit to foo.
write_skill ../foo_other.py foo "    return 'the other edit'"
expect_ok skl edit foo --file ../foo_other.py -m "the other edit"
other=$(git rev-parse HEAD)
touch "$SANDBOX/editor_go"
set +e
wait "$pslow"
rc=$?
set -e
err=$(cat "$SANDBOX/slow.err")
[ "$rc" -eq 1 ] || { echo "$err" >&2; fail "the edit that started before the other one exited $rc, expected 1"; }
contains "$err" "error: skill 'foo' was changed by another operation since this edit started"
contains "$err" "retry"
[ -z "$(cat "$SANDBOX/slow.out")" ] || fail "the refused edit printed on stdout"
# The other edit is intact; nothing else was committed.
equals "$(git rev-parse HEAD)" "$other" "HEAD after the refused edit"
equals "$(git show HEAD:skills/foo.py)" "$(cat ../foo_other.py)" "foo after the refused edit"
equals "$(cat skills/foo.py)" "$(cat ../foo_other.py)" "foo in the working tree"
equals "$(count_events)" "$((before + 1))" "edit events"
not_contains "$(git log --format= -p -- skills/foo.py)" "typed by hand" "history of foo"
# The typed text is kept, in the file the hint names.
kept=$(sed -n 's/.*your text is kept in \(.*\)$/\1/p' <<<"$err")
[ -n "$kept" ] || fail "the hint does not name the file with the typed text: $err"
[ -f "$kept" ] || fail "the hint names '$kept', which does not exist"
contains "$(cat "$kept")" 'return "typed by hand"' "kept file"

# Retrying with $EDITOR must not overwrite the kept text.
cat >"$SANDBOX/quick_editor.sh" <<'EOF'
#!/bin/sh
sed -i 's/the other edit/the retry/' "$1"
EOF
chmod +x "$SANDBOX/quick_editor.sh"
EDITOR="$SANDBOX/quick_editor.sh" expect_ok skl edit foo -m "retry"
contains "$OUT" "edit foo: retry"
contains "$(git show HEAD:skills/foo.py)" "the retry"
contains "$(cat "$kept")" 'return "typed by hand"' "kept file after a retry"
# And the kept text can be committed on purpose.
expect_ok skl edit foo --file "$kept" -m "my text after all"
contains "$(git show HEAD:skills/foo.py)" "typed by hand"

expect_ok skl fsck
contains "$OUT" "no problems found"
echo ok
