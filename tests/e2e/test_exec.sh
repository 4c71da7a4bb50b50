# skl exec: code on a scene in the sandboxed runtime, with the repository's skills; the account,
# --json, --render, --skill NAME@REV, errors with the skill's line, and a repository untouched by
# hostile code.
source "$(dirname "$0")/lib.sh"

py() { /usr/bin/python3 -c "$@"; }
png_size() {
  py 'import struct, sys
d = open(sys.argv[1], "rb").read(24)
assert d[:8] == b"\x89PNG\r\n\x1a\n" and d[12:16] == b"IHDR", "not a PNG"
print("%dx%d" % struct.unpack(">II", d[16:24]))' "$1"
}

new_repo
expect_ok skl scene new "2 blue blocks, 1 red block" --seed 1 --out "$SANDBOX/table.json"

# A skill in the repository, called by the task code (found with ast, not listed by hand).
cat >"$SANDBOX/stack.py" <<'PY'
def stack_on(top, bottom):
    """Put `top` on `bottom` and say so."""
    put_first_on_second(get_object_pose(top), get_object_pose(bottom))
    say(f"{top.id} on {bottom.id}")
PY
printf 'def stack_on(top, bottom):\n    """Put `top` on `bottom` and say so."""\n' >"$SANDBOX/header.py"
expect_ok skl propose stack_on --header "$SANDBOX/header.py" -m "stacking"
expect_ok skl edit stack_on --file "$SANDBOX/stack.py" -m "first version"
cat >"$SANDBOX/task.py" <<'PY'
objs = get_objects()
red = [o for o in objs if o.color == "red"][0]
blue = [o for o in objs if o.color == "blue"][0]
stack_on(red, blue)
print("done")
PY
snapshot_repo
expect_ok skl exec --scene "$SANDBOX/table.json" --code "$SANDBOX/task.py"
contains "$OUT" "rollout of task.py"
contains "$OUT" "skills: stack_on"
contains "$OUT" "moved red block (red_block_1) from (0.509, -0.192, 0.019) to"
contains "$OUT" "made: red block on blue block 'blue_block_1'"
contains "$OUT" "robot says: red_block_1 on blue_block_1"
contains "$OUT" "  | done"
same_repo

# --json: the final scene with yaw quaternions, messages, no error.
expect_ok skl exec --scene "$SANDBOX/table.json" --code "$SANDBOX/task.py" --json
equals "$(py 'import json, sys
d = json.load(sys.stdin)
red = [o for o in d["final_scene"]["objects"] if o["id"] == "red_block_1"][0]
blue = [o for o in d["final_scene"]["objects"] if o["id"] == "blue_block_1"][0]
dx, dy = red["position"][0] - blue["position"][0], red["position"][1] - blue["position"][1]
q = red["quaternion"]
print(d["error"], d["messages"], round(red["position"][2] - blue["position"][2], 2), (dx * dx + dy * dy) ** 0.5 < 0.002,
      q[0] == 0 and q[1] == 0, d["skills"], d["made"][0]["text"], d["timings"]["sim_s"] > 1)' <<<"$OUT")" \
  "None ['red_block_1 on blue_block_1'] 0.04 True True ['stack_on'] red block on blue block 'blue_block_1' True" "json"

# An error in the skill names the skill's file and line; exit 1; the account is still printed.
cat >"$SANDBOX/stack2.py" <<'PY'
def stack_on(top, bottom):
    """Put `top` on `bottom` and say so."""
    height = get_object_size(bottom)[2]
    return height / 0
PY
expect_ok skl edit stack_on --file "$SANDBOX/stack2.py" -m "broken version"
expect_rc 1 skl exec --scene "$SANDBOX/table.json" --code "$SANDBOX/task.py"
contains "$ERR" "error: the code raised ZeroDivisionError: float division by zero"
contains "$ERR" "at skills/stack_on.py line 4, in stack_on"
contains "$ERR" "called from task.py line 4"
contains "$OUT" "nothing moved"
expect_rc 1 skl exec --scene "$SANDBOX/table.json" --code "$SANDBOX/task.py" --json
equals "$(py 'import json, sys; e = json.load(sys.stdin)["error"]; print(e["type"], e["file"], e["line"], len(e["frames"]))' <<<"$OUT")" \
  "ZeroDivisionError skills/stack_on.py 4 2" "json error"

# --skill NAME@REV runs the older version.
expect_ok skl exec --scene "$SANDBOX/table.json" --code "$SANDBOX/task.py" --skill stack_on@1
contains "$OUT" "made: red block on blue block"
expect_rc 2 skl exec --scene "$SANDBOX/table.json" --code "$SANDBOX/task.py" --skill nosuch
contains "$ERR" "nosuch"

# --render: pictures and an animation.
expect_ok skl exec --scene "$SANDBOX/table.json" --code "$SANDBOX/task.py" --skill stack_on@1 --render "$SANDBOX/pics"
equals "$(png_size "$SANDBOX/pics/start.png") $(png_size "$SANDBOX/pics/end.png")" "640x480 640x480" "pictures"
equals "$(head -c 6 "$SANDBOX/pics/rollout.gif")" "GIF89a" "animation"

# A scene spec and a saved scene name work as --scene; unknown ones are exit 2.
printf 'say(len(get_objects()))\n' >"$SANDBOX/count.py"
expect_ok skl exec --scene "3 red blocks, 1 zone" --code "$SANDBOX/count.py"
contains "$OUT" "robot says: 4"
mkdir -p scenes && cp "$SANDBOX/table.json" scenes/t.json
expect_ok skl exec --scene t --code "$SANDBOX/count.py"
contains "$OUT" "robot says: 3"
expect_rc 2 skl exec --scene "$SANDBOX/nope.json" --code "$SANDBOX/count.py"
contains "$ERR" "no scene file"
expect_rc 2 skl exec --scene "3 purpl blocks" --code "$SANDBOX/count.py"
contains "$ERR" "unknown word 'purpl'"
expect_rc 2 skl exec --scene "$SANDBOX/table.json" --code "$SANDBOX/missing.py"
expect_rc 2 skl exec --scene "$SANDBOX/table.json"
rm -r scenes

# Hostile code: the kernel stops it; the repository, its files and $HOME are untouched.
snapshot_repo
cat >"$SANDBOX/evil.py" <<PY
os = np.load.__globals__["os"]
r = os.system("touch $SANDBOX/pwned")
for path in ["$SANDBOX/repo/skl.json", "$SANDBOX/repo/skills/stack_on.py", "$HOME/.skl-pwned"]:
    try:
        open(path, "a").write("pwned")
    except OSError as e:
        say(type(e).__name__)
open("local.txt", "w").write("scratch is writable")
say(open("local.txt").read())
os.fork()
PY
expect_rc 1 skl exec --scene "$SANDBOX/table.json" --code "$SANDBOX/evil.py"
contains "$OUT" "robot says: PermissionError"
contains "$OUT" "robot says: scratch is writable"
contains "$ERR" "PermissionError"
contains "$ERR" "at evil.py line 10"
[ ! -e "$SANDBOX/pwned" ] || fail "os.system ran a program"
[ ! -e "$HOME/.skl-pwned" ] || fail "wrote to \$HOME"
not_contains "$(cat skl.json)" "pwned"
not_contains "$(cat skills/stack_on.py)" "pwned"
same_repo

# Limits: time and memory, each a clear error within its limit.
printf 'x = 0\nwhile True:\n    x += 1\n' >"$SANDBOX/loop.py"
expect_rc 1 skl exec --scene "$SANDBOX/table.json" --code "$SANDBOX/loop.py" --time-limit 1.5
contains "$ERR" "limit of 1.5 s"
contains "$ERR" "loop.py line"
printf 'b = bytearray(3 * 2**30)\n' >"$SANDBOX/mem.py"
expect_rc 1 skl exec --scene "$SANDBOX/table.json" --code "$SANDBOX/mem.py" --memory-limit 512
contains "$ERR" "the code ran out of memory (its limit is 512 MB)"
expect_rc 2 skl exec --scene "$SANDBOX/table.json" --code "$SANDBOX/loop.py" --time-limit 0

# Outside a repository: the primitives only.
cd "$SANDBOX"
printf 'stack_on(1, 2)\n' >"$SANDBOX/uses_skill.py"
expect_rc 1 skl exec --scene "$SANDBOX/table.json" --code "$SANDBOX/uses_skill.py"
contains "$ERR" "name 'stack_on' is not defined"
expect_ok skl exec --scene "$SANDBOX/table.json" --code "$SANDBOX/count.py"
contains "$OUT" "robot says: 3"
