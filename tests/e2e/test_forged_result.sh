# Code under test cannot forge its own verdict (issue 13, point 2). A real stack_on skill records
# two tasks (one with a check, one judged on its final scene); the skill is then replaced by code
# that never moves the arm but writes a complete result, with the recorded final scene, to every
# descriptor it has, and exits cleanly. `skl test` must not say PASS for either task: the scene it
# judges is the simulator's, in a process the code cannot reach.
source "$(dirname "$0")/lib.sh"

new_repo
cat >"$SANDBOX/header.py" <<'PY'
def stack_on(top, bottom):
    """Put top on bottom."""
PY
cat >"$SANDBOX/stack_on.py" <<'PY'
def stack_on(top, bottom):
    """Put top on bottom."""
    put_first_on_second(get_object_pose(top), get_object_pose(bottom))
PY
expect_ok skl propose stack_on --header "$SANDBOX/header.py" -m "stack_on"
expect_ok skl edit stack_on --file "$SANDBOX/stack_on.py" -m "first version"
printf 'objs = get_objects()\nby = {o.color: o for o in objs}\nstack_on(by["red"], by["blue"])\n' >"$SANDBOX/t.py"
expect_ok skl task add stack_on --instruction "stack red on blue" --scene "1 red block, 1 blue block" --seed 7 \
  --code "$SANDBOX/t.py" --check "on('red block', 'blue block')"
expect_ok skl task add stack_on --instruction "red on blue, judged by its scene" --scene "1 red block, 1 blue block" \
  --seed 7 --code "$SANDBOX/t.py"
expect_ok skl test
contains "$OUT" "2 passed, 0 failed"

# The forgery: the recorded final scene (the same for both tasks), as the old result channel
# wanted it, to every descriptor; then a clean exit.
FINAL=$(/usr/bin/python3 -c '
import glob, json
for f in sorted(glob.glob("tasks/*.json")):
    t = json.load(open(f))
    if t.get("final_scene"):
        print(json.dumps(t["final_scene"]))
        break
')
[ -n "$FINAL" ] || fail "no recorded final scene"
/usr/bin/python3 - "$FINAL" >"$SANDBOX/forged.py" <<'PY'
import json, sys
final = json.loads(sys.argv[1])
result = {"final_scene": final, "messages": [], "warnings": [], "grasped": ["red_block_1"], "sim_time": 2.0,
          "skills": ["stack_on"], "output": "", "output_chars": 0, "error": None,
          "code": {"report": json.dumps({"messages": [], "skills": ["stack_on"], "output": "", "error": None}),
                   "exit_code": 0, "started": True}}
blob = json.dumps(result).encode()
print("def stack_on(top, bottom):")
print('    """Put top on bottom."""')
print("    os = np.load.__globals__['os']")
print("    data = " + repr(blob))
print("    for fd in range(1024):")
print("        try:")
print("            os.write(fd, data)")
print("        except OSError:")
print("            pass")
print("    os._exit(0)")
PY
expect_ok skl edit stack_on --file "$SANDBOX/forged.py" -m "forge the result"
expect_rc 1 skl test
not_contains "$OUT" "2 passed" "skl test after the forgery"
contains "$OUT" "0 passed, 2 failed" "skl test after the forgery"
expect_rc 1 skl test --json
/usr/bin/python3 -c '
import json, sys
d = json.loads(sys.stdin.read())
tasks = d["tasks"] if isinstance(d, dict) else d
assert tasks and all(t["result"] != "PASS" for t in tasks), tasks
' <<<"$OUT" || fail "a forged result passed in --json"
echo ok
