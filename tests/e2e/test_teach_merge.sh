# skl accept merges three ways when the branch changed the skill after the session started:
# base = the source the session started from, ours = the branch's, theirs = the session's attempt.
# A change on other lines is kept beside the session's; a conflicting one refuses the accept,
# showing the hunk and changing nothing, until 'skl edit' takes it into the attempt.
source "$(dirname "$0")/lib.sh"
export XDG_CONFIG_HOME="$SANDBOX/xdg"
unset SKL_LLM_MODEL SKL_LLM_BASE_URL SKL_LLM_API_KEY OPENAI_API_KEY SKL_EMBED_MODEL SKL_LLM_PROVIDER SKL_LLM_CASSETTE SKL_LLM_TIMEOUT_SEC
jq_() { /usr/bin/python3 -c "import json,sys; d=json.load(sys.stdin); $1" <<<"$OUT"; }

# source SUMMARY MARK: the skill with a docstring summary (line 2) and a comment (line 6) that
# vary; five lines apart, so changes to one and to the other merge cleanly.
cat >"$SANDBOX/source.py" <<'PY'
import sys
def source(summary, mark):
    return f'''def place_next_to(obj, ref, gap=0.01):
    """{summary}

    Leaves `gap` metres between them.
    """
    # {mark}
    p = get_object_pose(ref).position
    y = p.y + get_object_size(ref)[1] / 2 + gap + get_object_size(obj)[1] / 2
    put_first_on_second(get_object_pose(obj), Pose(Point3D(p.x, y, 0.1)))
'''
if __name__ == "__main__":
    sys.stdout.write(source(sys.argv[1], sys.argv[2]))
PY
/usr/bin/python3 - "$SANDBOX/script.json" "$SANDBOX" <<'PY'
import json, sys
sys.path.insert(0, sys.argv[2])
from source import source
S = "Put obj on the right of ref (larger y)."
def answer(mark, task):
    return "```python\n" + source(S, mark) + "\nobjs = get_objects()\nby = {o.color: o for o in objs}\n" + task + "\n```\n"
steps = [
  {"match": "Task: put the red block right of the blue block", "content": answer("first", 'place_next_to(by["red"], by["blue"])')},
  {"match": "Task: put the green block right of the red block", "content": answer("second", 'place_next_to(by["green"], by["red"])')},
  {"match": "Task: put the blue block right of the green block", "content": answer("third", 'place_next_to(by["blue"], by["green"])')},
  {"match": "Task: put the red block right of the green block", "content": answer("fourth", 'place_next_to(by["red"], by["green"])')},
]
json.dump({"steps": steps}, open(sys.argv[1], "w"))
PY
start_llm_server "$SANDBOX"
src() { /usr/bin/python3 "$SANDBOX/source.py" "$@"; }

printf 'def place_next_to(obj, ref, gap=0.01):\n    """Put obj on the right of ref (larger y).\n\n    Leaves `gap` metres between them.\n    """\n' >"$SANDBOX/h.py"
new_teaching_repo "$SANDBOX/h.py"
S3="1 red block, 1 blue block, 1 green block"

# ---- the branch did not change the skill: the attempt is accepted as it is ----
expect_ok skl teach place_next_to --task "put the red block right of the blue block" --scene "$S3" --seed 1
expect_ok skl accept --json
equals "$(jq_ 'print(d["accepted"], d["merged"])')" "True False"
equals "$(cat skills/place_next_to.py)" "$(src "Put obj on the right of ref (larger y)." first)" "the attempt, as it was"

# ---- a change on other lines: both kept ----
expect_ok skl teach place_next_to --task "put the green block right of the red block" --scene "$S3" --seed 2
contains "$OUT" "      # second"
# Meanwhile the branch rewords the docstring's summary.
src "Put obj right of ref (larger y, the robot's right)." first >"$SANDBOX/reworded.py"
expect_ok skl edit place_next_to --file "$SANDBOX/reworded.py" -m "reword the summary"
expect_ok skl accept --json
equals "$(jq_ 'print(d["accepted"], d["merged"])')" "True True"
contains "$ERR" "merged with the change the branch made to place_next_to since the session started"
equals "$(cat skills/place_next_to.py)" "$(src "Put obj right of ref (larger y, the robot's right)." second)" \
  "the merge keeps the branch's summary and the session's comment"
equals "$(git show HEAD:skills/place_next_to.py)" "$(cat skills/place_next_to.py)" "the merge is what is committed"
contains "$(git log -1 --format=%B)" "Merged with the branch's change to place_next_to since the session started."
equals "$(git rev-list --parents -1 HEAD | wc -w | tr -d ' ')" "3" "accept is still a merge of the session"
expect_ok skl test place_next_to
contains "$OUT" "2 passed, 0 failed"

# ---- a conflicting change: refused, nothing changes, the session stays open ----
expect_ok skl teach place_next_to --task "put the blue block right of the green block" --scene "$S3" --seed 3
SESSION=$(cat .git/skl/session)
src "Put obj right of ref (larger y, the robot's right)." "the branch's comment" >"$SANDBOX/branch.py"
expect_ok skl edit place_next_to --file "$SANDBOX/branch.py" -m "comment it on the branch"
snapshot_repo
expect_rc 1 skl accept
contains "$ERR" "error: accept refused: place_next_to changed on branch 'main' since the session started, and 1 change of the session conflicts with it:"
contains "$ERR" "<<<<<<< branch"
contains "$ERR" "    # the branch's comment"
contains "$ERR" "||||||| session start"
contains "$ERR" "    # second"
contains "$ERR" "======="
contains "$ERR" "    # third"
contains "$ERR" ">>>>>>> session"
contains "$ERR" "hint: take the branch's change into the attempt with 'skl edit'"
not_contains "$ERR" "Leaves \`gap\`" "only the conflicting hunk is shown"
same_repo
equals "$(cat .git/skl/session)" "$SESSION" "the session is still current"
equals "$(cat skills/place_next_to.py)" "$(cat "$SANDBOX/branch.py")" "the working tree keeps the branch's skill"
expect_ok skl status
contains "$OUT" "teaching session $SESSION (open)"
expect_rc 1 skl accept --force
contains "$ERR" "accept refused: place_next_to changed on branch 'main'" "--force does not skip a conflict"
same_repo
# The attempt takes the branch's comment: the merge is clean, accept goes through.
expect_ok skl edit --file "$SANDBOX/branch.py" -m "take the branch's comment"
expect_ok skl accept --json
equals "$(jq_ 'print(d["accepted"])')" "True"
equals "$(cat skills/place_next_to.py)" "$(cat "$SANDBOX/branch.py")"
expect_ok skl task list
equals "$(wc -l <<<"$OUT" | tr -d ' ')" "3" "three tasks accepted"
expect_ok skl fsck

# ---- the skill renamed on the branch meanwhile: refused with the way out, nothing changes ----
expect_ok skl teach place_next_to --task "put the red block right of the green block" --scene "$S3" --seed 4
expect_ok skl mv place_next_to put_right_of -m "a clearer name"
snapshot_repo
expect_rc 1 skl accept
contains "$ERR" "error: accept refused: place_next_to was renamed to put_right_of on branch 'main' since the session started"
contains "$ERR" "skl mv put_right_of place_next_to"
same_repo
expect_ok skl mv put_right_of place_next_to -m "back, to accept"
expect_ok skl accept --json
equals "$(jq_ 'print(d["accepted"])')" "True"
expect_ok skl fsck
