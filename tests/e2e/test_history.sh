# propose, edit, show, diff, mv, rm, revert, log — and what plain git sees.
source "$(dirname "$0")/lib.sh"
new_repo

write_skill ../h.py move_block "    ..."
expect_ok skl propose move_block --header ../h.py -m "needed for stacking"
contains "$OUT" "propose move_block: needed for stacking"

write_skill ../v1.py move_block "    return 1"
expect_ok skl edit move_block --file ../v1.py -m "first body"
write_skill ../v2.py move_block "    return 2"
expect_ok skl edit move_block --file ../v2.py -m "second body"

# Plain git sees the events, their trailers and the files.
equals "$(git log --format=%s | head -1)" "edit move_block: second body" "git log subject"
trailers=$(git log -1 --format=%B | git interpret-trailers --parse)
contains "$trailers" "Skl-Event: edit"
contains "$trailers" "Skl-Skill: move_block"
equals "$(git show HEAD:skills/move_block.py)" "$(cat ../v2.py)" "committed source"
equals "$(cat skills/move_block.py)" "$(cat ../v2.py)" "working tree source"
[ -z "$(git status --porcelain)" ] || fail "working tree not clean: $(git status --porcelain)"

# Versions: @1 is the first edit, @2 the second.
expect_ok skl show move_block@1 --source
equals "$OUT" "$(cat ../v1.py)" "version 1"
expect_ok skl show move_block --json
contains "$OUT" '"version": 2'
expect_rc 2 skl show move_block@7
contains "$ERR" "has 2 versions; there is no version 7"
expect_rc 2 skl show move_block@nosuchrev
contains "$ERR" "unknown revision 'nosuchrev'"
expect_rc 2 skl show nosuch
contains "$ERR" "error: no skill named 'nosuch'"

expect_ok skl diff move_block@1 move_block@2
contains "$OUT" "-    return 1"
contains "$OUT" "+    return 2"
contains "$OUT" "--- a/skills/move_block.py"
expect_ok skl diff move_block --stat
contains "$OUT" "skills/move_block.py | 2 +-"

# mv keeps the id and the history.
expect_ok skl mv move_block move_next_to
[ -f skills/move_next_to.py ] && [ ! -f skills/move_block.py ] || fail "working tree not renamed"
contains "$(cat skills/move_next_to.py)" "def move_next_to("
expect_ok skl log move_next_to --oneline
contains "$OUT" "edit move_block: first body" "log across the rename"
expect_ok skl show move_next_to@1 --source
contains "$OUT" "return 1"

# revert restores an earlier version as a new commit.
expect_ok skl revert move_next_to@1 -m "the second body broke stacking"
contains "$(cat skills/move_next_to.py)" "return 1"
contains "$(cat skills/move_next_to.py)" "def move_next_to("
equals "$(git log -1 --format=%B | git interpret-trailers --parse | grep Skl-Event)" "Skl-Event: revert"
expect_ok skl log --oneline
equals "$(echo "$OUT" | wc -l)" "6" "events after revert"

# rm, then revert brings it back with the same id.
id=$(skl show move_next_to --json | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
expect_ok skl rm move_next_to
[ ! -e skills/move_next_to.py ] || fail "rm left the file"
expect_rc 2 skl show move_next_to
expect_ok skl revert move_next_to
equals "$(skl show move_next_to --json | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')" "$id" "id after restore"

# Filters.
expect_ok skl log --event edit --oneline
equals "$(echo "$OUT" | wc -l)" "2" "edit events"
expect_rc 2 skl log --event bogus
contains "$ERR" "unknown event kind 'bogus'"
expect_ok skl log -n 1 --json
equals "$(echo "$OUT" | /usr/bin/python3 -c 'import json,sys; print(len(json.load(sys.stdin)))')" "1" "-n 1"
expect_ok skl log --graph --oneline
contains "$OUT" "* "
echo ok
