# skl task add and skl test on a real library: 4 skills (place_at called by place_next_to, called
# by line_up; stack_on on its own) and 8 tasks written by hand. All pass; moving place_at's
# target 3 cm breaks its tasks and its callers' with per-object diagnostics, not stack_on's; a
# second run is answered from the cache; JUnit validates, TAP parses, shards partition.
source "$(dirname "$0")/lib.sh"
py() { /usr/bin/python3 -c "$@"; }
jq_() { /usr/bin/python3 -c "import json,sys; d=json.load(sys.stdin); $1" <<<"$OUT"; }

new_repo
skill() {  # skill NAME FILE: propose from the file's header, then the full source
  /usr/bin/python3 - "$2" >"$SANDBOX/header.py" <<'PY'
import sys
src = open(sys.argv[1]).read().splitlines(True)
out = []
for line in src:
    out.append(line)
    if line.strip().endswith('"""') and len(out) > 1:
        break
print("".join(out), end="")
PY
  expect_ok skl propose "$1" --header "$SANDBOX/header.py" -m "$1"
  expect_ok skl edit "$1" --file "$2" -m "first version of $1"
}
cat >"$SANDBOX/place_at.py" <<'PY'
def place_at(obj, x, y):
    """Put obj down with its centre at (x, y) on the table."""
    put_first_on_second(get_object_pose(obj), Pose(Point3D(x, y, 0.1)))
PY
cat >"$SANDBOX/place_next_to.py" <<'PY'
def place_next_to(obj, ref, gap=0.01):
    """Put obj on the right of ref (larger y), `gap` metres between them."""
    p = get_object_pose(ref).position
    place_at(obj, p.x, p.y + get_object_size(ref)[1] / 2 + gap + get_object_size(obj)[1] / 2)
PY
cat >"$SANDBOX/line_up.py" <<'PY'
def line_up(objs):
    """Put objs in a row from left to right, starting where the first one is."""
    for prev, obj in zip(objs, objs[1:]):
        place_next_to(obj, prev)
PY
cat >"$SANDBOX/stack_on.py" <<'PY'
def stack_on(top, bottom):
    """Put top on bottom."""
    put_first_on_second(get_object_pose(top), get_object_pose(bottom))
PY
for s in place_at place_next_to line_up stack_on; do skill $s "$SANDBOX/$s.py"; done

code() { printf 'objs = get_objects()\nby = {o.color: o for o in objs}\n%s\n' "$1" >"$SANDBOX/$2.py"; }
code 'place_at(by["red"], 0.45, -0.2)' t1
code 'place_at(by["red"], 0.55, 0.15)' t2
code 'place_at(by["blue"], 0.6, -0.05)' t3
code 'place_next_to(by["red"], by["blue"])' t4
code 'place_next_to(by["green"], by["red"], gap=0.02)' t5
code 'line_up([by["blue"], by["red"], by["green"]])' t6
code 'stack_on(by["red"], by["blue"])' t7
code 'stack_on(by["green"], by["red"])' t8
S2="1 red block, 1 blue block"
S3="1 red block, 1 blue block, 1 green block"
add() { expect_ok skl task add "$@"; }
add place_at --instruction "put the red block at the back left" --scene "$S2" --seed 1 --code "$SANDBOX/t1.py"
add place_at --instruction "put the red block front right" --scene "$S2" --seed 2 --code "$SANDBOX/t2.py"
add place_at --instruction "move the blue block to the front" --scene "$S3" --seed 3 --code "$SANDBOX/t3.py"
add place_next_to --instruction "red block right of the blue block" --scene "$S2" --seed 4 --code "$SANDBOX/t4.py" \
  --check "right_of('red block', 'blue block')" --check "distance('red block', 'blue block') < 0.055"
add place_next_to --instruction "green next to red, 2 cm apart" --scene "$S3" --seed 5 --code "$SANDBOX/t5.py"
add line_up --instruction "line up blue, red and green" --scene "$S3" --seed 6 --code "$SANDBOX/t6.py"
add stack_on --instruction "stack the red block on the blue one" --scene "$S2" --seed 7 --code "$SANDBOX/t7.py" \
  --check "on('red block', 'blue block')"
add stack_on --instruction "green on red" --scene "$S3" --seed 8 --code "$SANDBOX/t8.py" --json
contains "$OUT" '"task": "tk-'
expect_ok skl task list
equals "$(wc -l <<<"$OUT")" "8" "eight tasks"
contains "$OUT" "place_next_to  red block right of the blue block  [2 checks]"
expect_ok skl task list stack_on --json
equals "$(jq_ 'print(len(d))')" "2"
TK7=$(jq_ 'print([t["id"] for t in d if t["instruction"].startswith("stack the red")][0])')
expect_ok skl task show "${TK7#tk-}"
contains "$OUT" "task $TK7 of stack_on"
contains "$OUT" "on('red block', 'blue block')"
contains "$OUT" "made: red block on blue block"
equals "$(git log -1 --format=%s "$(git log --format=%H -n 1 --grep="$TK7")")" "accept stack_on: stack the red block on the blue one"
contains "$(git log --format=%B -n 1 --grep="$TK7")" "Skl-Task: $TK7"

# Bad input changes nothing.
snapshot_repo
expect_rc 2 skl task add nosuch --instruction x --scene "$S2" --code "$SANDBOX/t1.py"
contains "$ERR" "error: no skill named 'nosuch'"
expect_rc 2 skl task add stack_on --instruction x --scene "$S2" --code "$SANDBOX/t7.py" --check "on('red block',"
contains "$ERR" "error:"
expect_rc 2 skl task add stack_on --instruction x --scene "$S2" --code "$SANDBOX/t7.py" --check "onn('red block', 'blue block')"
contains "$ERR" "on"
expect_rc 1 skl task add stack_on --instruction x --scene "$S2" --code "$SANDBOX/t7.py" --check "on('blue block', 'red block')"
contains "$ERR" "its checks fail on its own rollout"
printf 'objs = get_objects()\n1/0\n' >"$SANDBOX/bad.py"
expect_rc 1 skl task add stack_on --instruction x --scene "$S2" --code "$SANDBOX/bad.py"
contains "$ERR" "ZeroDivisionError"
same_repo

# All pass.
expect_ok skl test --jobs 2
contains "$OUT" "8 passed, 0 failed"
contains "$ERR" "8 tasks, 8 rollouts on 2 jobs, 0 cached"
not_contains "$OUT" "(cached)"
# Nothing changed: every result from the cache, no rollout at all.
expect_ok skl test --json
equals "$(jq_ 'print(d["rollouts"], d["cached"], all(t["cached"] for t in d["tasks"]), d["summary"]["passed"])')" "0 8 True 8"
expect_ok skl test
equals "$(grep -c '(cached)' <<<"$OUT")" "8" "every line cached"
# --no-cache runs them again.
expect_ok skl test --no-cache --json
equals "$(jq_ 'print(d["rollouts"], d["cached"])')" "8 0"
# Another runtime build is another key (a copy of skl-runtime stands for one): everything runs
# again, once.
cp "$(dirname "$SKL")/skl-runtime" "$SANDBOX/skl-runtime"
export SKL_RUNTIME="$SANDBOX/skl-runtime"
expect_ok skl test --json
equals "$(jq_ 'print(d["rollouts"], d["cached"], d["summary"]["passed"])')" "8 0 8" "a new runtime re-runs every task"
expect_ok skl test --json
equals "$(jq_ 'print(d["rollouts"], d["cached"])')" "0 8"
unset SKL_RUNTIME
expect_ok skl test --json
equals "$(jq_ 'print(d["rollouts"], d["cached"])')" "0 8" "the first runtime's results are still there"

# Scope: stack_on alone; place_at with its callers.
expect_ok skl test stack_on --json
equals "$(jq_ 'print(sorted(set(t["skill"] for t in d["tasks"])), len(d["tasks"]))')" "['stack_on'] 2"
expect_ok skl test place_at --json
equals "$(jq_ 'print(sorted(set(t["skill"] for t in d["tasks"])), len(d["tasks"]))')" "['line_up', 'place_at', 'place_next_to'] 6"
expect_ok skl test --task "$TK7" --json
equals "$(jq_ 'print([t["task"] for t in d["tasks"]])')" "['$TK7']"
expect_rc 2 skl test nosuch
contains "$ERR" "error: no skill named 'nosuch'"
expect_rc 2 skl test --shard 3/2
expect_rc 2 skl test --jitter 5,x

# Break the inner skill: 3 cm further to the front.
sed 's/Pose(Point3D(x, y, 0.1))/Pose(Point3D(x + 0.03, y, 0.1))/' "$SANDBOX/place_at.py" >"$SANDBOX/place_at_off.py"
expect_ok skl edit place_at --file "$SANDBOX/place_at_off.py" -m "place 3 cm further to the front"
expect_rc 1 skl test
contains "$OUT" "2 passed, 6 failed"
for t in "put the red block at the back left" "line up blue, red and green" "green next to red, 2 cm apart"; do
  contains "$OUT" "$t" "a failing task is listed"
done
contains "$OUT" "red_block_1: 30."  "the moved object and its error in mm"
contains "$OUT" "mm from its expected place"
contains "$OUT" "check failed: "    "the failing check of the right_of task"
contains "$OUT" "pictures: "
expect_rc 1 skl test --json
equals "$(jq_ 'print(sorted((t["skill"], t["result"]) for t in d["tasks"]))')" \
  "[('line_up', 'FAIL'), ('place_at', 'FAIL'), ('place_at', 'FAIL'), ('place_at', 'FAIL'), ('place_next_to', 'FAIL'), ('place_next_to', 'FAIL'), ('stack_on', 'PASS'), ('stack_on', 'PASS')]"
# stack_on's tasks did not run again: their inputs did not change.
equals "$(jq_ 'print(sorted(t["cached"] for t in d["tasks"] if t["skill"] == "stack_on"))')" "[True, True]"
# Placed 3 cm off on the open table, a block ends 3 cm off; the one placed 3 cm off into the
# green block beside it lands partly on it and tips off (issue 14: contact is simulated), further.
errors=$(jq_ 'print(sorted(round(o["xy_error_mm"]) for t in d["tasks"] if t["skill"] == "place_at" for o in t["trial_results"][0]["oracle"]["objects"] if not o["ok"]))')
equals "$(/usr/bin/python3 -c "e = $errors; print(len(e) == 3 and all(abs(x - 30) <= 3 for x in e[:2]) and e[2] > 33)")" "True"
for f in $(jq_ 'print(" ".join(p for t in d["tasks"] for p in t["pictures"]))'); do
  [ -s "$f" ] || fail "picture $f missing"
done
equals "$(git status --porcelain)" "" ".skl/ artifacts are not changes to commit"
expect_rc 1 skl test --changed HEAD~1 --json
equals "$(jq_ 'print(len(d["tasks"]), d["summary"]["failed"])')" "6 6"

# JUnit validates against the schema; TAP parses; the shards partition the tasks.
expect_rc 1 skl test --junit "$SANDBOX/junit.xml"
xmllint --noout --schema "$SKL_SOURCE_DIR/tests/support/junit.xsd" "$SANDBOX/junit.xml" 2>"$SANDBOX/xmllint.err" ||
  fail "JUnit output does not validate: $(cat "$SANDBOX/xmllint.err")"
equals "$(grep -c '<testsuite ' "$SANDBOX/junit.xml") $(grep -c '<testcase ' "$SANDBOX/junit.xml") $(grep -c '<failure ' "$SANDBOX/junit.xml")" "4 8 6"
expect_rc 1 skl test --tap
printf '%s\n' "$OUT" >"$SANDBOX/out.tap"
equals "$(perl -MTAP::Parser -e 'my $p = TAP::Parser->new({source => $ARGV[0]}); while (my $r = $p->next) {} my @e = $p->parse_errors; print scalar($p->tests_run), " ", scalar($p->passed), " ", scalar($p->failed), " ", scalar(@e), "\n"' "$SANDBOX/out.tap")" \
  "8 2 6 0" "TAP: run, passed, failed, parse errors"
expect_rc 1 skl test --shard 1/2 --json
S1=$(jq_ 'print(" ".join(t["task"] for t in d["tasks"]))')
skl test --shard 2/2 --json >"$SANDBOX/s2.json" || true
S2IDS=$(py 'import json,sys; print(" ".join(t["task"] for t in json.load(open(sys.argv[1]))["tasks"]))' "$SANDBOX/s2.json")
expect_rc 1 skl test --json
ALL=$(jq_ 'print(" ".join(sorted(t["task"] for t in d["tasks"])))')
equals "$(tr ' ' '\n' <<<"$S1 $S2IDS" | sort | tr '\n' ' ' | sed 's/ $//')" "$ALL" "shards 1/2 and 2/2 cover each task exactly once"

# Trials on seeded perturbations: stack_on survives 5 mm and 5 degrees of jitter.
expect_ok skl test stack_on --trials 3 --jitter 5,5 --json
equals "$(jq_ 'print([(t["result"], t["trials"], len(set(r["seed"] for r in t["trial_results"]))) for t in d["tasks"]])')" \
  "[('PASS', 3, 3), ('PASS', 3, 3)]"

# Fix it: back to passing; --record stores the results as a git note.
expect_ok skl revert place_at -m "3 cm off was wrong"
expect_ok skl test --record
contains "$OUT" "8 passed, 0 failed"
equals "$(ls .skl/artifacts | wc -l | tr -d ' ')" "0" "the pictures of failures fixed since are gone"
NOTE=$(git notes --ref skl-tests show HEAD)
equals "$(py 'import json,sys; d=json.loads(sys.argv[1]); print(d["summary"]["passed"], len(d["tasks"]))' "$NOTE")" "8 8"
# The note records each task's rollout time; shards then balance those times, not the count:
# every task in one shard, and the two shards' recorded times differ by at most the longest task.
equals "$(py 'import json,sys; t=json.loads(sys.argv[1])["tasks"].values(); print(all(isinstance(x["ms"], int) and x["ms"] > 0 for x in t))' "$NOTE")" "True"
expect_ok skl test --shard 1/2 --json
printf '%s\n' "$OUT" >"$SANDBOX/b1.json"
expect_ok skl test --shard 2/2 --json
printf '%s\n' "$OUT" >"$SANDBOX/b2.json"
equals "$(py '
import json, sys
ms = {k: v["ms"] for k, v in json.loads(sys.argv[1])["tasks"].items()}
a = [t["task"] for t in json.load(open(sys.argv[2]))["tasks"]]
b = [t["task"] for t in json.load(open(sys.argv[3]))["tasks"]]
covered = sorted(a + b) == sorted(ms) and not set(a) & set(b)
print(covered, abs(sum(ms[x] for x in a) - sum(ms[x] for x in b)) <= max(ms.values()))' "$NOTE" "$SANDBOX/b1.json" "$SANDBOX/b2.json")" "True True" \
  "shards by recorded time: a partition, balanced within the longest task"
# On a detached HEAD, as CI checks out (here the commit before the revert, 3 cm off): failures
# are recorded too, the note goes on that commit, and no branch moves.
git checkout -q --detach HEAD~1
BRANCH_TIP=$(git rev-parse main)
expect_rc 1 skl test --record
contains "$OUT" "2 passed, 6 failed"
equals "$(py 'import json,sys; print(json.loads(sys.argv[1])["commit"])' "$(git notes --ref skl-tests show HEAD)")" "$(git rev-parse HEAD)"
equals "$(git rev-parse main)" "$BRANCH_TIP" "recording moved no branch"
expect_ok skl undo
contains "$OUT" "refs/notes/skl-tests"
git notes --ref skl-tests show HEAD >/dev/null 2>&1 && fail "undo kept the detached commit's note"
git switch -q main

# Removing a task is one commit and undoable.
expect_ok skl task rm "$TK7" -m "not needed"
expect_ok skl task list
equals "$(wc -l <<<"$OUT")" "7"
expect_ok skl undo
expect_ok skl task list
equals "$(wc -l <<<"$OUT")" "8"

# A task that uses a skill as a value, without a call, depends on it all the same: stack_on's
# source never names place_at, yet moving place_at re-runs (and fails) this task of stack_on.
code 'move = place_at
move(by["red"], 0.5, 0.1)' t9
add stack_on --instruction "red block through an alias of place_at" --scene "$S2" --seed 9 --code "$SANDBOX/t9.py"
expect_ok skl test stack_on --json
equals "$(jq_ 'print(d["summary"]["passed"], d["cached"])')" "3 2"
expect_ok skl edit place_at --file "$SANDBOX/place_at_off.py" -m "3 cm off again"
expect_rc 1 skl test stack_on --json
equals "$(jq_ 'print(sorted((t["instruction"], t["result"], t["cached"]) for t in d["tasks"]))')" \
  "[('green on red', 'PASS', True), ('red block through an alias of place_at', 'FAIL', False), ('stack the red block on the blue one', 'PASS', True)]"
