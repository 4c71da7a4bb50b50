# skl bisect in a history of 20 commits, and skl diff --behaviour between two versions.
source "$(dirname "$0")/lib.sh"
jq_() { /usr/bin/python3 -c "import json,sys; d=json.load(sys.stdin); $1" <<<"$OUT"; }

new_repo
printf 'def place_at(obj, x, y):\n    """Put obj down with its centre at (x, y)."""\n' >"$SANDBOX/header.py"
expect_ok skl propose place_at --header "$SANDBOX/header.py"
version() {  # version N OFFSET: the skill, with a comment naming the revision and an x offset
  printf 'def place_at(obj, x, y):\n    """Put obj down with its centre at (x, y)."""\n    # revision %s\n    put_first_on_second(get_object_pose(obj), Pose(Point3D(x + %s, y, 0.1)))\n' "$1" "$2" >"$SANDBOX/v.py"
}
version 1 0
expect_ok skl edit place_at --file "$SANDBOX/v.py" -m "first version"
printf 'objs = get_objects()\nplace_at(objs[0], 0.5, 0.1)\n' >"$SANDBOX/task.py"
expect_ok skl task add place_at --instruction "put the first block at (0.5, 0.1)" --scene "2 red blocks" --code "$SANDBOX/task.py" --json
TASK=$(jq_ 'print(d["task"])')
GOOD=$(git rev-parse HEAD)
# 20 more commits: harmless ones, then the one that breaks the task (offset 4 cm), then more.
for n in $(seq 2 21); do
  if [ "$n" -lt 14 ]; then version "$n" 0.001; else version "$n" 0.04; fi
  if [ "$n" -eq 14 ]; then msg="start 4 cm further to the front"; else msg="tidy up, revision $n"; fi
  expect_ok skl edit place_at --file "$SANDBOX/v.py" -m "$msg"
  [ "$n" -eq 14 ] && BREAKING=$(git rev-parse HEAD)
done
equals "$(git rev-list --count "$GOOD"..HEAD)" "20" "twenty commits to search"

expect_ok skl bisect "$TASK"
contains "$OUT" "$BREAKING is the first commit where task $TASK fails"
contains "$OUT" "event: edit"
contains "$OUT" "start 4 cm further to the front"
contains "$OUT" "mm from its expected place"
contains "$ERR" "probes over 20 commits"
expect_ok skl bisect "$TASK" --good "$GOOD" --bad HEAD --json
equals "$(jq_ 'print(d["first_bad"], d["event"], d["candidates"], len(d["probes"]) <= 7)')" "$BREAKING edit 20 True"
# Nothing to bisect: it passes at the bad end, or fails at the good one.
expect_rc 1 skl bisect "$TASK" --bad "$BREAKING~1"
contains "$ERR" "passes at"
expect_rc 1 skl bisect "$TASK" --good "$BREAKING"
contains "$ERR" "does not pass at the good commit"
expect_rc 2 skl bisect tk-nosuch
contains "$ERR" "no task 'tk-nosuch'"
expect_rc 2 skl bisect "$TASK" --good nosuchrev

# Behavioural diff: version 1 passes, the current version fails, with its error.
expect_ok skl diff --behaviour place_at@1 place_at --json
equals "$(jq_ 't = d["tasks"][0]; print(len(d["tasks"]), t["a"]["result"], t["b"]["result"], round(t["b"]["max_error_mm"]))')" "1 PASS FAIL 40"
expect_ok skl diff --behaviour place_at@1 place_at
contains "$OUT" "$TASK"
contains "$OUT" "PASS    FAIL"
expect_ok skl diff --behaviour place_at@2 place_at@3 --only-changed
contains "$ERR" "no task behaves differently"
expect_rc 2 skl diff place_at@1 place_at --only-changed
