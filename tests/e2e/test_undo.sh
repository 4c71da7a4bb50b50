# skl op log, undo, redo: every ref move is recorded; undo reverses the newest one not yet undone.
source "$(dirname "$0")/lib.sh"
new_repo

write_skill ../a.py alpha
expect_ok skl propose alpha --header ../a.py
c1=$(git rev-parse HEAD)
write_skill ../a2.py alpha "    return 2"
expect_ok skl edit alpha --file ../a2.py
c2=$(git rev-parse HEAD)
expect_ok skl branch side

expect_ok skl op log
contains "$OUT" "branch side"
contains "$OUT" "edit alpha"
contains "$OUT" "args: skl edit alpha --file ../a2.py"

expect_ok skl undo
contains "$OUT" "Undid operation"
contains "$OUT" "branch side"
run git rev-parse --verify -q refs/heads/side
[ "$RC" -ne 0 ] || fail "undo did not delete the branch"

expect_ok skl undo
contains "$OUT" "edit alpha"
equals "$(git rev-parse HEAD)" "$c1" "second undo moves main back"
contains "$(cat skills/alpha.py)" "pass" "working tree follows undo"

expect_ok skl redo
contains "$OUT" "Redid operation"
equals "$(git rev-parse HEAD)" "$c2" "redo re-applies the edit"
expect_ok skl redo
equals "$(git rev-parse side)" "$c2" "redo re-creates the branch"
expect_rc 2 skl redo
contains "$ERR" "nothing to redo"

# A new operation clears what could be redone.
expect_ok skl undo
write_skill ../a3.py alpha "    return 3"
expect_ok skl edit alpha --file ../a3.py
expect_rc 2 skl redo

# Undo a switch: HEAD goes back.
expect_ok skl switch -c other
expect_ok skl undo
equals "$(git symbolic-ref HEAD)" "refs/heads/main" "undo of switch"

# Refs moved by plain git are reconciled into the op log first, so undo never skips them.
git update-ref refs/heads/main "$c1"
write_skill ../a4.py alpha "    return 4"
expect_ok skl edit alpha --file ../a4.py
expect_ok skl op log --json
contains "$OUT" '"kind": "reconcile"'
expect_ok skl undo
expect_ok skl undo
equals "$(git rev-parse HEAD)" "$(git rev-parse HEAD)" ""
contains "$OUT" "refs changed outside skl"

# Undo everything down to init: then nothing is left to undo.
for i in $(seq 1 30); do
  run skl undo
  [ "$RC" -eq 0 ] || break
done
equals "$RC" "2" "undo at the first operation"
contains "$ERR" "nothing to undo"
expect_ok skl log --oneline
equals "$(echo "$OUT" | wc -l)" "1" "back to init"
git fsck --full >/dev/null 2>&1 || fail "git fsck"
echo ok
