# Teaching end to end: the real binary, repository, simulator, runtime and the loopback LLM server
# with scripted answers. One skill taught over three tasks with corrections; accept refused while
# a correction breaks task 1; back to an earlier turn; three candidates and pick; LLM failures and
# a killed skl leave the session intact and resumable.
source "$(dirname "$0")/lib.sh"
export XDG_CONFIG_HOME="$SANDBOX/xdg"
unset SKL_LLM_MODEL SKL_LLM_BASE_URL SKL_LLM_API_KEY OPENAI_API_KEY SKL_EMBED_MODEL SKL_LLM_PROVIDER SKL_LLM_CASSETTE SKL_LLM_TIMEOUT_SEC
jq_() { /usr/bin/python3 -c "import json,sys; d=json.load(sys.stdin); $1" <<<"$OUT"; }

# The scripted answers: a fenced block with the function and the task code. GAP and MARK vary.
/usr/bin/python3 - "$SANDBOX/script.json" <<'PY'
import json, sys
def answer(gap, mark, task, prose=True):
    code = f'''def place_next_to(obj, ref, gap={gap}):
    """Put obj on the right of ref (larger y), leaving `gap` metres between them."""
    # {mark}
    p = get_object_pose(ref).position
    y = p.y + get_object_size(ref)[1] / 2 + gap + get_object_size(obj)[1] / 2
    put_first_on_second(get_object_pose(obj), Pose(Point3D(p.x, y, 0.1)))

objs = get_objects()
by = {{o.color: o for o in objs}}
{task}
'''
    return ("Here is the skill and the task code.\n\n" if prose else "") + "```python\n" + code + "```\n"
T1 = 'place_next_to(by["red"], by["blue"])'
T2 = 'place_next_to(by["green"], by["red"])'
T3 = 'place_next_to(by["blue"], by["green"])'
steps = [
  # task 1: a 5 cm gap, corrected to 1 cm
  {"match": "Task: put the red block right of the blue block", "content": answer(0.05, "t1-first", T1)},
  {"match": "The user's correction: leave only a 1 cm gap", "content": answer(0.01, "t1-fixed", T1)},
  # task 2: right first time; a correction for the log
  {"match": "Task: put the green block right of the red block", "content": answer(0.01, "t2-first", T2, prose=False)},
  {"match": "The user's correction: say what you did", "content": answer(0.01, "t2-said", T2)},
  # task 3: attempt one fine, attempt two worse (breaks task 1), back to one, then candidates
  {"match": "Task: put the blue block right of the green block", "content": answer(0.01, "attempt-one", T3)},
  {"match": "The user's correction: make the gap 3 cm", "content": answer(0.03, "attempt-two", T3)},
  {"match": "The user's correction: keep it as it was but comment it", "content": answer(0.01, "attempt-three", T3)},
  {"match": "The user's correction: now break it on purpose", "content": answer(0.03, "breaks-task-1", T3)},
  {"match": "The user's correction: undo that", "content": answer(0.01, "repaired", T3)},
  {"match": "The user's correction: garbage please", "content": "I cannot write code today."},
  {"match": "Your answer could not be used", "content": "Still no code, sorry."},
  {"match": "The user's correction: timeout please", "fault": "delay", "seconds": 5, "content": "late"},
  {"match": "The user's correction: slow please", "fault": "delay", "seconds": 60, "content": "late"},
  {"match": "Write the complete function", "contents": [answer(0.01, "cand-1", T3), answer(0.011, "cand-2", T3), answer(0.012, "cand-3", T3)]},
  # skl run: flat task code with the library (the actor prompt)
  {"match": "Task: put the green block right of the blue block", "content": "```python\nobjs = get_objects()\nby = {o.color: o for o in objs}\nplace_next_to(by['green'], by['blue'])\n```\n", "repeat": 2},
  # a fifth session, abandoned
  {"match": "Task: put the red block right of the blue block", "content": answer(0.01, "again", T1)},
]
json.dump({"steps": steps}, open(sys.argv[1], "w"))
PY
start_llm_server "$SANDBOX"
last_request() { /usr/bin/python3 -c 'import json,sys; l=[json.loads(x) for x in open(sys.argv[1])]; print(l[-1]["body"]["messages"][-1]["content"])' "$SANDBOX/requests.jsonl"; }

new_teaching_repo
S2="1 red block, 1 blue block"
S3="1 red block, 1 blue block, 1 green block"

# ---- task 1: generate, correct, accept ----
expect_ok skl teach place_next_to --task "put the red block right of the blue block" --scene "$S2" --seed 1
contains "$OUT" "turn 1 (generate)"
contains "$OUT" "moved red block"
contains "$OUT" "earlier tasks: none yet"
contains "$OUT" "pictures: .skl/sessions/"
contains "$ERR" "is open"
SESSION1=$(git for-each-ref --format='%(refname:lstrip=3)' refs/skl/sessions/)
expect_ok skl correct "leave only a 1 cm gap"
contains "$OUT" "turn 2 (correct)"
contains "$OUT" "-    # t1-first"
contains "$OUT" "+    # t1-fixed"
contains "$(last_request)" "# t1-first" "the correction prompt carries the previous attempt"
expect_ok skl status
contains "$OUT" "teaching session $SESSION1 (open)"
expect_ok skl accept --json
equals "$(jq_ 'print(d["accepted"], d["forced"])')" "True False"
TASK1=$(jq_ 'print(d["task"])')
expect_ok skl task list
contains "$OUT" "$TASK1  place_next_to  put the red block right of the blue block"
grep -q "gap=0.01" skills/place_next_to.py || fail "the accepted source is the corrected one"

# ---- task 2 ----
expect_ok skl teach place_next_to --task "put the green block right of the red block" --scene "$S3" --seed 2
contains "$OUT" "earlier tasks with this version: 1 of 1 pass"
expect_ok skl correct "say what you did"
expect_ok skl accept

# ---- task 3: back, a regression refused, candidates ----
expect_ok skl teach place_next_to --task "put the blue block right of the green block" --scene "$S3" --seed 3
expect_ok skl correct "make the gap 3 cm"
contains "$OUT" "+    # attempt-two"
expect_ok skl back 1
contains "$OUT" "turn 3 (back)"
expect_ok skl correct "keep it as it was but comment it"
contains "$(last_request)" "# attempt-one" "after back 1 the prompt holds attempt 1's code"
not_contains "$(last_request)" "# attempt-two" "and not attempt 2's"
expect_ok skl correct "now break it on purpose"
contains "$OUT" "earlier tasks with this version: 0 of 2 pass"
snapshot_repo
expect_rc 1 skl accept
contains "$ERR" "accept refused: 2 earlier tasks fail with this version"
contains "$ERR" "$TASK1"
contains "$ERR" "mm from its expected place"
expect_ok skl correct "undo that"
contains "$OUT" "earlier tasks with this version: 2 of 2 pass"
# Candidates: three rollouts, pick the second.
expect_ok skl retry --candidates 3 --json
equals "$(jq_ 't=d["turns"][-1]; print(len(t["candidates"]), all(c["ok"] for c in t["candidates"]), t["chosen"])')" "3 True 1"
expect_ok skl pick 2 --json
equals "$(jq_ 't=d["turns"][-1]; print(t["event"], t["chosen"], "cand-2" in t["candidates"][t["chosen"]-1]["skill_source"])')" "pick 2 True"

# The current final scene, saved for later tasks.
expect_ok skl scene save lined_up --json
equals "$(jq_ 'print(d["path"], d["turn"])')" "scenes/lined_up.json $(skl status | grep -c '^  turn ')"
[ -f scenes/lined_up.json ] || fail "the saved scene is in the working tree"
expect_rc 2 skl scene save lined_up
contains "$ERR" "already exists"

# ---- LLM failures leave the session intact ----
N=$(skl status | grep -c '^  turn ')
expect_rc 1 skl correct "garbage please"
contains "$ERR" "not usable code"
contains "$(last_request)" "Your answer could not be used" "one re-ask, saying what was wrong"
equals "$(skl status | grep -c '^  turn ')" "$N" "a failed turn adds nothing"
# The LLM takes longer than the time limit: a clear error, nothing recorded.
SKL_LLM_TIMEOUT_SEC=1 expect_rc 3 skl correct "timeout please"
contains "$ERR" "did not answer within 1 s"
equals "$(skl status | grep -c '^  turn ')" "$N" "a timed-out turn adds nothing"
# Killed mid-turn (the LLM is slow): the repository stays valid, the session resumable.
skl correct "slow please" >/dev/null 2>&1 &
PID=$!
for _ in $(seq 200); do grep -q "slow please" "$SANDBOX/requests.jsonl" 2>/dev/null && break; sleep 0.05; done
kill -9 $PID; wait $PID 2>/dev/null || true
expect_ok skl fsck
equals "$(skl status | grep -c '^  turn ')" "$N" "a killed turn adds nothing"
expect_ok skl accept
expect_ok skl task list
equals "$(wc -l <<<"$OUT")" "3" "three tasks taught"

# ---- skl run: the library used without learning ----
snapshot_repo
expect_ok skl run "put the green block right of the blue block" --scene "$S3" --seed 4 --json
equals "$(jq_ 'print(d["ok"], d["skills_called"], "place_next_to" in d["skills_offered"])')" "True ['place_next_to'] True"
contains "$(last_request)" "def place_next_to" "the retrieved skill is in the actor prompt"
same_repo
expect_ok skl run "put the green block right of the blue block" --scene "$S3" --seed 4 --save --json
equals "$(jq_ 'print(d["saved"]["subject"])')" "accept place_next_to: put the green block right of the blue block"
expect_ok skl task list
equals "$(wc -l <<<"$OUT")" "4" "the saved run is a fourth task"

# ---- history with plain git ----
LOG=$(git log --format='%s%n%(trailers:key=Skl-Event,valueonly)' --all)
for e in propose generate correct back pick accept; do contains "$LOG" "$e" "event $e in git log"; done
equals "$(git log --format=%s --grep='^Skl-Event: accept' | wc -l | tr -d ' ')" "4" "three accepts and a saved run"
equals "$(git log --merges --format=%s | wc -l | tr -d ' ')" "3" "each accept merges its session"
TURN=$(git log --all --format=%H --grep="Skl-Session: $SESSION1" --grep="Skl-Turn: 2" --all-match | head -1)
git show "$TURN:sessions/$SESSION1/turn-002.json" >"$SANDBOX/turn.json" || fail "the turn record is reachable"
/usr/bin/python3 -c 'import json,sys; t=json.load(open(sys.argv[1])); m=t["transcript"]["messages"]; assert "leave only a 1 cm gap" in m[-1]["content"]; assert "t1-fixed" in t["transcript"]["answers"][0]' "$SANDBOX/turn.json" ||
  fail "the turn holds the rendered prompt and the raw answer"
contains "$(git log -1 --format=%B "$TURN")" "Skl-Model: scripted-1"
contains "$(git log -1 --format=%B "$TURN")" "Skl-Prompt: "

# Abandon keeps the ref.
expect_ok skl teach place_next_to --task "put the red block right of the blue block" --scene "$S2" --seed 9 --no-input
SESSION5=$(skl status | sed -n 's/^teaching session \(s-[0-9a-f]*\).*/\1/p')
expect_ok skl abandon "not needed"
git rev-parse -q --verify "refs/skl/sessions/$SESSION5" >/dev/null || fail "the abandoned session's ref is kept"
expect_rc 2 skl correct "anything"
contains "$ERR" "no teaching session is open"
