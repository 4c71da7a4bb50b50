# skl undo works across teaching (issue 7): undoing an accept takes the task and the skill version
# off the branch and opens the session again, current, so it can be accepted again; redo puts the
# accept back; undoing a turn moves the session back one turn. The library comes from skl demo.
source "$(dirname "$0")/lib.sh"
unset SKL_LLM_MODEL SKL_LLM_BASE_URL SKL_LLM_API_KEY OPENAI_API_KEY SKL_EMBED_MODEL SKL_LLM_PROVIDER SKL_LLM_CASSETTE

expect_ok skl demo "$SANDBOX/demo"
cd "$SANDBOX/demo"
ACCEPTED=$(git rev-parse main)
TASKS=$(skl task list | wc -l)
SESSION=$(git log -1 --format=%B main | sed -n 's/^Skl-Session: //p')
[ -n "$SESSION" ] || fail "the accept commit names no session"
expect_ok skl status
not_contains "$OUT" "$SESSION"

expect_ok skl undo
contains "$OUT" "accept place_next_to"
contains "$OUT" "Session $SESSION is open again and current"
equals "$(git rev-parse main)" "$(git rev-parse "$ACCEPTED^1")" "the branch is back before the accept"
equals "$(skl task list | wc -l)" "$((TASKS - 1))" "the accepted task is gone with it"
expect_ok skl status
contains "$OUT" "$SESSION"
expect_ok skl session list --json
equals "$(echo "$OUT" | /usr/bin/python3 -c 'import json,sys; s=[x for x in json.load(sys.stdin) if x["id"]==sys.argv[1]][0]; print(s["status"], s["current"])' "$SESSION")" "open True"

# Redo puts the accept back; the session is accepted again.
expect_ok skl redo
equals "$(git rev-parse main)" "$ACCEPTED" "redo restores the accept"
equals "$(skl task list | wc -l)" "$TASKS"
expect_ok skl session list --json
equals "$(echo "$OUT" | /usr/bin/python3 -c 'import json,sys; print([x for x in json.load(sys.stdin) if x["id"]==sys.argv[1]][0]["status"])' "$SESSION")" "accepted"

# Undo again, then accept again: the gate re-runs the earlier tasks and the task comes back.
expect_ok skl undo
contains "$OUT" "is open again and current"
TURNS=$(git rev-list --count "refs/skl/sessions/$SESSION")
expect_ok skl accept
contains "$OUT" "accept place_next_to: put the blue block right of the green block"
equals "$(skl task list | wc -l)" "$TASKS" "accepted again"
equals "$(git rev-parse main^2)" "$(git rev-parse "refs/skl/sessions/$SESSION")" "the new accept merges the same session"
equals "$(git rev-list --count "refs/skl/sessions/$SESSION")" "$TURNS" "accepting again adds no turn"

expect_ok skl fsck
