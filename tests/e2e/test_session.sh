# skl session list | switch: every session with its state and turns; back to an older open
# session after a second skl teach made another current; refusals (unknown, accepted, abandoned,
# another branch) change nothing.
source "$(dirname "$0")/lib.sh"
export XDG_CONFIG_HOME="$SANDBOX/xdg"
unset SKL_LLM_MODEL SKL_LLM_BASE_URL SKL_LLM_API_KEY OPENAI_API_KEY SKL_EMBED_MODEL SKL_LLM_PROVIDER SKL_LLM_CASSETTE SKL_LLM_TIMEOUT_SEC
jq_() { /usr/bin/python3 -c "import json,sys; d=json.load(sys.stdin); $1" <<<"$OUT"; }

/usr/bin/python3 - "$SANDBOX/script.json" <<'PY'
import json, sys
def answer(mark, task):
    return f'''```python
def place_next_to(obj, ref, gap=0.01):
    """Put obj on the right of ref (larger y), leaving `gap` metres between them."""
    # {mark}
    p = get_object_pose(ref).position
    y = p.y + get_object_size(ref)[1] / 2 + gap + get_object_size(obj)[1] / 2
    put_first_on_second(get_object_pose(obj), Pose(Point3D(p.x, y, 0.1)))

objs = get_objects()
by = {{o.color: o for o in objs}}
{task}
```
'''
steps = [
  {"match": "The user's correction: back on the first one", "content": answer("first-corrected", 'place_next_to(by["red"], by["blue"])')},
  {"match": "Task: put the red block right of the blue block", "content": answer("first", 'place_next_to(by["red"], by["blue"])')},
  {"match": "Task: put the blue block right of the red block", "content": answer("second", 'place_next_to(by["blue"], by["red"])')},
  {"match": "Task: put the green block right of the red block", "content": answer("third", 'place_next_to(by["green"], by["red"])'), "repeat": 2},
]
json.dump({"steps": steps}, open(sys.argv[1], "w"))
PY
start_llm_server "$SANDBOX"

new_teaching_repo
current() { cat .git/skl/session 2>/dev/null || echo none; }

expect_ok skl session list
equals "$OUT" "" "no sessions yet: nothing on stdout"
contains "$ERR" "no teaching sessions yet"
expect_ok skl session list --json
equals "$OUT" "[]"

# Two sessions: the second becomes current.
expect_ok skl teach place_next_to --task "put the red block right of the blue block" --scene "1 red block, 1 blue block" --seed 1
S1=$(current)
expect_ok skl teach place_next_to --task "put the blue block right of the red block" --scene "1 red block, 1 blue block" --seed 2
S2=$(current)
[ "$S1" != "$S2" ] || fail "the second teach opens a second session"
expect_ok skl session list
equals "$(wc -l <<<"$OUT" | tr -d ' ')" "2"
contains "$(sed -n 1p <<<"$OUT")" "  $S1  open       1 turn   place_next_to  \"put the red block right of the blue block\"  (main)"
contains "$(sed -n 2p <<<"$OUT")" "* $S2  open       1 turn   place_next_to  \"put the blue block right of the red block\"  (main)"
expect_ok skl session list --json
equals "$(jq_ 'print([(s["id"], s["status"], s["turns"], s["current"], s["skill"]) for s in d])')" \
  "[('$S1', 'open', 1, False, 'place_next_to'), ('$S2', 'open', 1, True, 'place_next_to')]"
equals "$(jq_ 'print(d[0]["instruction"], "|", d[0]["ref"], "|", d[0]["head"] == d[0]["head"].strip() and len(d[0]["head"]))')" \
  "put the red block right of the blue block | refs/skl/sessions/$S1 | 40"

# Back to the first: the turn commands act on it, the second is untouched.
S2_HEAD=$(git rev-parse "refs/skl/sessions/$S2")
expect_ok skl session switch "$S1"
contains "$OUT" "session $S1 is current: place_next_to, \"put the red block right of the blue block\", turn 1"
equals "$(current)" "$S1"
expect_ok skl status
contains "$OUT" "teaching session $S1 (open)"
contains "$OUT" "another open session: $S2 ('skl session switch ID')" "skl status names the other open session"
expect_ok skl correct "back on the first one"
contains "$OUT" "session $S1, turn 2 (correct)"
contains "$OUT" "+    # first-corrected"
equals "$(git rev-parse "refs/skl/sessions/$S2")" "$S2_HEAD" "the other session did not move"
expect_ok skl session list --json
equals "$(jq_ 'print([(s["turns"], s["current"]) for s in d])')" "[(2, True), (1, False)]"

# Refusals change nothing: an unknown id.
snapshot_repo
expect_rc 2 skl session switch s-000000000000
contains "$ERR" "error: no session 's-000000000000'"
contains "$ERR" "skl session list"
same_repo
equals "$(current)" "$S1" "a refused switch keeps the current session"

# Accepted: listed as such, not switchable.
expect_ok skl accept
equals "$(current)" "none"
expect_ok skl session list --json
equals "$(jq_ 'print([(s["status"], s["current"]) for s in d])')" "[('accepted', False), ('open', False)]"
snapshot_repo
expect_rc 2 skl session switch "$S1"
contains "$ERR" "session $S1 is accepted; only an open session can be continued"
same_repo
equals "$(current)" "none"

# Abandoned: likewise.
expect_ok skl session switch "$S2"
expect_ok skl abandon "not this one"
expect_rc 2 skl session switch "$S2"
contains "$ERR" "session $S2 is abandoned"
equals "$(current)" "none"

# Started on another branch: switch to the branch first.
expect_ok skl teach place_next_to --task "put the green block right of the red block" --scene "1 red block, 1 green block" --seed 3
S3=$(current)
expect_ok skl branch other
expect_ok skl switch other
snapshot_repo
expect_rc 2 skl session switch "$S3"
contains "$ERR" "session $S3 was started on branch 'main', not on 'other'"
contains "$ERR" "skl switch main"
same_repo
expect_ok skl switch main
expect_ok skl teach place_next_to --task "put the green block right of the red block" --scene "1 red block, 1 green block" --seed 4
expect_ok skl session switch "$S3" --json
equals "$(jq_ 'print(d["id"], d["status"], d["turns"])')" "$S3 open 1"
equals "$(current)" "$S3"
expect_ok skl session list
equals "$(grep -c '^\* ' <<<"$OUT")" "1" "exactly one current session"
contains "$OUT" "* $S3  open"

expect_rc 2 skl session
expect_rc 2 skl session switch
