# Bytes a JSON reader or writer chokes on are errors, never "fatal: internal error" (issue 13
# point 7): a number out of range in a committed record, a skill source that is not UTF-8, and
# arguments that are not UTF-8. Each names the file (and the JSON path, or the option), exits 2,
# or is a problem of skl fsck (exit 1); nothing is changed.
source "$(dirname "$0")/lib.sh"
jq_() { /usr/bin/python3 -c "import json,sys; d=json.load(sys.stdin); $1" <<<"$OUT"; }
no_fatal() { not_contains "$ERR" "fatal:" "stderr of the last command"; }

new_repo
printf 'def place_at(obj, x, y):\n    """Put obj down with its centre at (x, y)."""\n    put_first_on_second(get_object_pose(obj), Pose(Point3D(x, y, 0.1)))\n' >"$SANDBOX/place_at.py"
printf 'def place_at(obj, x, y):\n    """Put obj down with its centre at (x, y)."""\n' >"$SANDBOX/header.py"
expect_ok skl propose place_at --header "$SANDBOX/header.py"
expect_ok skl edit place_at --file "$SANDBOX/place_at.py" -m "a body"
printf 'objs = get_objects()\nplace_at(objs[0], 0.5, 0.1)\n' >"$SANDBOX/task.py"
expect_ok skl task add place_at --instruction "put the first block at (0.5, 0.1)" --scene "2 red blocks" --code "$SANDBOX/task.py"

# ---- a number out of range in a committed scene (plain git) --------------------------------------
expect_ok skl scene new "1 red block" --name huge
mkdir -p scenes
/usr/bin/python3 - "$OUT" <<'EOF'
import json, sys
s = json.loads(sys.argv[1])
s["objects"][0]["position"][2] = 12345.5
open("scenes/huge.json", "w").write(json.dumps(s, indent=2, sort_keys=True).replace("12345.5", "1e999") + "\n")
EOF
git add scenes/huge.json
git commit -q -m "a scene with a number no double holds"
snapshot_repo
expect_rc 1 skl fsck
no_fatal
contains "$OUT" "scenes/huge.json: \$.objects[0].position[2]: the number '1e999' at line"
contains "$OUT" "is out of range"
expect_rc 2 skl exec --scene huge --code "$SANDBOX/task.py"
no_fatal
contains "$ERR" "error: "
contains "$ERR" "scenes/huge.json: \$.objects[0].position[2]: the number '1e999'"
expect_rc 2 skl scene show scenes/huge.json
contains "$ERR" "\$.objects[0].position[2]: the number '1e999'"
same_repo
git rm -q scenes/huge.json
git commit -q -m "remove the scene"

# ---- a task record with a number out of range --------------------------------------------------
TASK=$(ls tasks/ | head -1)
sed -i '0,/"format_version": 1/s//"format_version": 1e999/' "tasks/$TASK"
grep -q 1e999 "tasks/$TASK" || fail "could not plant the number"
git commit -q -am "a task with a number no double holds"
expect_rc 1 skl fsck
no_fatal
contains "$OUT" "tasks/$TASK: \$.final_scene.format_version: the number '1e999' at line 6, column 23 is out of range"
expect_ok skl task list
contains "$ERR" "warning: skipped tasks/$TASK: \$.final_scene.format_version: the number '1e999'"
# Not a task that passes: an ERROR, so the accept gate and CI see it.
expect_rc 1 skl test
no_fatal
contains "$OUT" "ERROR"
contains "$OUT" "tasks/$TASK: \$.final_scene.format_version: the number '1e999'"
git revert --no-edit HEAD >/dev/null

# ---- a skill source that is not UTF-8 (plain git) -------------------------------------------------
printf 'def place_at(obj, x, y):\n    """Put obj down with its centre at (x, y). \377"""\n    put_first_on_second(get_object_pose(obj), Pose(Point3D(x, y, 0.1)))\n' >skills/place_at.py
git commit -q -am "a docstring that is not UTF-8"
expect_ok skl index rebuild
snapshot_repo
expect_rc 2 skl test
no_fatal
contains "$ERR" "error: 'skills/place_at.py' is not valid UTF-8: byte 0xff at line 2, column 48"
expect_ok skl status --json
equals "$(jq_ 'print(d["skills"][0]["name"])')" "place_at" "status --json with a bad docstring"
expect_ok skl status
contains "$OUT" "place_at"
expect_ok skl show place_at --json
contains "$(jq_ 'print(d["source"])')" "(x, y). "$'\xef\xbf\xbd' "the bad byte as U+FFFD in JSON"
expect_ok skl show place_at
contains "$OUT" '(x, y). \xff"""'
expect_ok skl log --json
expect_rc 1 skl fsck
no_fatal
contains "$OUT" "skills/place_at.py: the source of 'place_at' is not valid UTF-8: byte 0xff at line 2, column 48"
same_repo
# Recording such a file is refused.
cp skills/place_at.py "$SANDBOX/bad.py"
git revert --no-edit HEAD >/dev/null
expect_ok skl index rebuild
snapshot_repo
expect_rc 2 skl edit place_at --file "$SANDBOX/bad.py"
no_fatal
contains "$ERR" "error: the source of 'place_at' is not valid UTF-8: byte 0xff at line 2, column 48"
same_repo

# ---- arguments that are not UTF-8 ------------------------------------------------------------------
BAD=$'put it \xff there'
for args in "run|$BAD|--scene|2 red blocks" "search|$BAD" "teach|place_at|--task|$BAD|--scene|2 red blocks" \
  "task|add|place_at|--instruction|$BAD|--scene|2 red blocks|--code|$SANDBOX/task.py" "propose|$BAD|--no-input" \
  "edit|place_at|--file|$SANDBOX/place_at.py|-m|$BAD" "scene|new|$BAD"; do
  IFS='|' read -r -a argv <<<"$args"
  snapshot_repo
  expect_rc 2 skl "${argv[@]}"
  no_fatal
  contains "$ERR" "error: " "'skl ${argv[0]}' with an argument that is not UTF-8"
  contains "$ERR" "is not valid UTF-8: byte 0xff at line 1, column 8"
  [ -z "$OUT" ] || fail "'skl ${argv[0]}' printed on stdout: $OUT"
  same_repo
done
# A file name may be any bytes: it is not checked, and the operation log keeps it readable.
cp "$SANDBOX/task.py" "$SANDBOX/"$'t\xff.py'
expect_ok skl exec --scene "2 red blocks" --code "$SANDBOX/"$'t\xff.py'
cp "$SANDBOX/place_at.py" "$SANDBOX/"$'p\xff.py'
printf '    # a comment\n' >>"$SANDBOX/"$'p\xff.py'
expect_ok skl edit place_at --file "$SANDBOX/"$'p\xff.py'
expect_ok skl op log --json
contains "$(jq_ 'print(d[0]["command"])')" 'p\xff.py'
expect_ok skl fsck
echo ok
