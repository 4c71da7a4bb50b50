# --scene in words: not a file, a saved scene or a compact spec, so skl teach and skl run send it
# through the task_setup prompt; the answer is parsed strictly (a spec or every object), validated,
# re-asked once when malformed, and recorded with the turn; a malformed spec stays an error, and
# words with a slash in them are words, not a missing file.
source "$(dirname "$0")/lib.sh"
export XDG_CONFIG_HOME="$SANDBOX/xdg"
unset SKL_LLM_MODEL SKL_LLM_BASE_URL SKL_LLM_API_KEY OPENAI_API_KEY SKL_EMBED_MODEL SKL_LLM_PROVIDER SKL_LLM_CASSETTE SKL_LLM_TIMEOUT_SEC
jq_() { /usr/bin/python3 -c "import json,sys; d=json.load(sys.stdin); $1" <<<"$OUT"; }

/usr/bin/python3 - "$SANDBOX/script.json" <<'PY'
import json, sys
code = '''```python
def place_next_to(obj, ref, gap=0.01):
    """Put obj on the right of ref (larger y), leaving `gap` metres between them."""
    p = get_object_pose(ref).position
    y = p.y + get_object_size(ref)[1] / 2 + gap + get_object_size(obj)[1] / 2
    put_first_on_second(get_object_pose(obj), Pose(Point3D(p.x, y, 0.1)))

objs = get_objects()
by = {o.color: o for o in objs}
place_next_to(by["red"], by["blue"])
```
'''
def obj(i, color, x, y):
    return {"id": i, "type": "block", "color": color, "size": [0.04, 0.04, 0.04], "position": [x, y, 0.019],
            "quaternion": [0, 0, 0, 1], "category": "rigid"}
scene = {"format_version": 1, "objects": [obj("red_block", "red", 0.5, 0.0), obj("blue_block", "blue", 0.5, -0.1)]}
steps = [
  # skl run's actor prompt (first: it also holds the accepted task as an example)
  {"match": "Task: put the red block right of the blue one", "content": "```python\nobjs = get_objects()\nby = {o.color: o for o in objs}\nplace_next_to(by['red'], by['blue'])\n```\n"},
  # skl teach: a full scene, right away
  {"match": "The scene: a red block in the middle and a blue one 10 cm to its left",
   "content": "The scene:\n```json\n" + json.dumps(scene) + "\n```\n"},
  {"match": "Task: put the red block right of the blue block", "content": code},
  # skl run: prose first, then a spec after the re-ask
  {"match": "The scene: two blocks, a red and a blue one, left/right anywhere", "content": "A red block and a blue block."},
  {"match": "Your answer could not be used:\n- The answer is not JSON", "content": "```json\n{\"spec\": \"1 red block, 1 blue block\"}\n```"},
  # unusable twice: a clear error, nothing recorded
  {"match": "The scene: something impossible", "content": "{\"spec\": \"4 purpel blocks\"}"},
  {"match": "Your answer could not be used:\n- The spec", "content": "no"},
]
json.dump({"steps": steps}, open(sys.argv[1], "w"))
PY
start_llm_server "$SANDBOX"
requests() { wc -l <"$SANDBOX/requests.jsonl" | tr -d ' '; }

new_teaching_repo

# ---- skl teach: the words become the session's scene ----
expect_ok skl teach place_next_to --task "put the red block right of the blue block" \
  --scene "a red block in the middle and a blue one 10 cm to its left" --seed 1
contains "$ERR" "asking scripted-1 to set up the scene…"
contains "$ERR" "the scene, set up from your words:"
contains "$ERR" "red_block (block, red) at (0.500, 0.000, 0.019)"
contains "$ERR" "blue_block (block, blue) at (0.500, -0.100, 0.019)"
contains "$OUT" "moved red block (red_block) from (0.500, 0.000, 0.019)"
SESSION=$(cat .git/skl/session)
git show "refs/skl/sessions/$SESSION:sessions/$SESSION/session.json" >"$SANDBOX/session.json"
/usr/bin/python3 -c 'import json,sys; s=json.load(open(sys.argv[1])); assert sorted(o["id"] for o in s["scene"]["objects"]) == ["blue_block", "red_block"], s["scene"]' \
  "$SANDBOX/session.json" || fail "the session's scene is the one set up"
git show "refs/skl/sessions/$SESSION:sessions/$SESSION/turn-001.json" >"$SANDBOX/turn.json"
/usr/bin/python3 - "$SANDBOX/turn.json" <<'PY' || fail "the first turn records the task-setup call"
import json, sys
t = json.load(open(sys.argv[1]))["transcript"]["task_setup"]
assert t["family"] == "task_setup", t["family"]
assert "The scene: a red block in the middle" in t["messages"][-1]["content"]
assert "The scene is for the task: put the red block right of the blue block" in t["messages"][-1]["content"]
assert "```json" in t["answers"][0] and t["reasks"] == [] and len(t["calls"]) == 1
assert t["spec"] == "" and len(t["scene"]["objects"]) == 2
PY
expect_ok skl accept
TASK=$(skl task list | awk '{print $1}')
expect_ok skl task show "$TASK" --json
equals "$(jq_ 'print(sorted(o["id"] for o in d["scene"]["objects"]))')" "['blue_block', 'red_block']" "the task keeps the scene"

# ---- skl run: prose, one re-ask naming the problem, then a spec ----
snapshot_repo
expect_ok skl run "put the red block right of the blue one" --scene "two blocks, a red and a blue one, left/right anywhere" --seed 5 --json
equals "$(jq_ 'print(d["ok"], d["scene_setup"]["spec"], len(d["scene_setup"]["answers"]), len(d["scene_setup"]["reasks"]))')" \
  "True 1 red block, 1 blue block 2 1"
contains "$(jq_ 'print(d["scene_setup"]["reasks"][0])')" "The answer is not JSON"
same_repo

# ---- the model's scene is unusable twice: a clear error, no session ----
N=$(git for-each-ref refs/skl/sessions/ | wc -l)
snapshot_repo
expect_rc 1 skl teach place_next_to --task "put the red block right of the blue block" --scene "something impossible"
contains "$ERR" "error: the model's scene could not be used, even after one re-ask"
contains "$ERR" "the spec \"4 purpel blocks\" does not read"
same_repo
equals "$(git for-each-ref refs/skl/sessions/ | wc -l)" "$N" "no session was opened"

# ---- what is not words: a malformed spec, a missing file; no LLM request for them ----
R=$(requests)
expect_rc 2 skl teach place_next_to --task "put the red block right of the blue block" --scene "4 blu blocks"
contains "$ERR" "is not a scene file, a saved scene or a scene spec"
expect_rc 2 skl run "anything" --scene "scenes/nope.json"
contains "$ERR" "no scene file 'scenes/nope.json'"
equals "$(requests)" "$R" "neither asked the LLM"
# Commands without an LLM do not take words.
expect_rc 2 skl exec --scene "a red block in the middle" --code /dev/null
contains "$ERR" "is not a scene file"
