# Repository content and code output never drive the terminal (issue 13 point 6): an OSC title
# sequence, BEL, CR and a C1 CSI in a commit message, a docstring, a task instruction and code
# output are shown (^[ ^G ^M \u009b) in every human-readable output, and come out exact
# (JSON-escaped) with --json. skl's own colours still reach a terminal.
source "$(dirname "$0")/lib.sh"
jq_() { /usr/bin/python3 -c "import json,sys; d=json.load(sys.stdin); $1" <<<"$OUT"; }

EVIL=$(printf '\033]0;pwned\007 and\rback \302\233')  # OSC 0 "pwned" BEL, CR, C1 CSI (U+009B)
SHOWN='^[]0;pwned^G and^Mback \u009b'

# raw_free WHAT FILE...: no C0 control but \n and \t, no DEL, no C1 control, in any of the files.
raw_free() {
  local what=$1
  shift
  /usr/bin/python3 - "$what" "$@" <<'EOF' || fail "$1: raw control characters reached the terminal"
import re, sys
bad = re.compile(rb"[\x00-\x08\x0b-\x1f\x7f]|\xc2[\x80-\x9f]")
ok = True
for path in sys.argv[2:]:
    data = open(path, "rb").read()
    m = bad.search(data)
    if m:
        print(f"{sys.argv[1]}: {path} holds {m.group()!r} at byte {m.start()}: {data[max(0, m.start() - 30):m.start() + 30]!r}", file=sys.stderr)
        ok = False
sys.exit(0 if ok else 1)
EOF
}
# human CMD...: CMD exits 0; its stdout and stderr hold no raw control character.
human() {
  expect_ok "$@"
  raw_free "'$*'" "$SANDBOX/.out" "$SANDBOX/.err"
}

new_repo
printf 'def place_at(obj, x, y):\n    """Put obj down at (x, y). %s"""\n' "$EVIL" >"$SANDBOX/header.py"
expect_ok skl propose place_at --header "$SANDBOX/header.py" -m "proposed: $EVIL"
printf 'def place_at(obj, x, y):\n    """Put obj down at (x, y). %s"""\n    put_first_on_second(get_object_pose(obj), Pose(Point3D(x, y, 0.1)))\n' "$EVIL" >"$SANDBOX/place_at.py"
expect_ok skl edit place_at --file "$SANDBOX/place_at.py" -m "a body: $EVIL"
printf 'objs = get_objects()\nplace_at(objs[0], 0.5, 0.1)\nprint("code says: \\033]0;pwned\\007\\rand \\x9b")\n' >"$SANDBOX/task.py"
expect_ok skl task add place_at --instruction "put it at (0.5, 0.1) $EVIL" --scene "2 red blocks" --code "$SANDBOX/task.py" --json
TASK=$(jq_ 'print(d["task"])')
# A pulled commit made with plain git: its message and a changed docstring.
sed -i "s/Put obj down at/Put obj down, now at/" skills/place_at.py
git commit -q -am "plain git: $EVIL" -m "body $EVIL"
expect_ok skl index rebuild

human skl log
contains "$OUT" "plain git: $SHOWN"
contains "$OUT" "body $SHOWN"
human skl log --oneline
contains "$OUT" "plain git: $SHOWN"
human skl log --graph
human skl show place_at
contains "$OUT" "Put obj down, now at (x, y). $SHOWN"
human skl show place_at@1
human skl status
human skl task list
contains "$OUT" "put it at (0.5, 0.1) $SHOWN"
human skl task show "$TASK"
contains "$OUT" "instruction: put it at (0.5, 0.1) $SHOWN"
human skl search "put it at"
contains "$OUT" "$SHOWN"
human skl index dump
contains "$OUT" "$SHOWN"
human skl diff place_at@1 place_at@2
human skl op log
contains "$OUT" "$SHOWN" "the recorded command line"
human skl test
human skl exec --scene "2 red blocks" --code "$SANDBOX/task.py"
contains "$OUT" "code says: ^[]0;pwned^G^Mand \\u009b"
human skl fsck

# An error that quotes repository content: shown too.
expect_rc 2 skl show "place_at@$(printf 'x\033[2J')"
raw_free "an error quoting an argument" "$SANDBOX/.out" "$SANDBOX/.err"
contains "$ERR" "x^[[2J"

# --json: the exact text, escaped by JSON.
expect_ok skl log --json
equals "$(jq_ 'print(repr(d[0]["subject"]))')" "$(/usr/bin/python3 -c 'import sys; print(repr(sys.argv[1]))' "plain git: $EVIL")" "subject in log --json"
contains "$OUT" '\u001b]0;pwned\u0007 and\rback \u009b'
raw_free "log --json" "$SANDBOX/.out"
expect_ok skl task show "$TASK" --json
equals "$(jq_ 'print(repr(d["instruction"]))')" "$(/usr/bin/python3 -c 'import sys; print(repr(sys.argv[1]))' "put it at (0.5, 0.1) $EVIL")"
expect_ok skl exec --scene "2 red blocks" --code "$SANDBOX/task.py" --json
contains "$(jq_ 'print(repr(d["output"]))')" "code says: \\x1b]0;pwned\\x07\\rand \\x9b"

# --source is the file's text, byte for byte, when it does not go to a terminal.
skl show place_at --source >"$SANDBOX/source.py"
cmp -s "$SANDBOX/source.py" skills/place_at.py || fail "show --source changed the source"

# On a terminal (script(1) gives skl one): skl's colours still arrive, the content's codes do not.
if script -qec true /dev/null >/dev/null 2>&1; then
  script -qec "'$SKL' log -n 1" /dev/null >"$SANDBOX/tty.out" </dev/null 2>&1 || true
  unset NO_COLOR
  script -qec "'$SKL' log -n 1" /dev/null >"$SANDBOX/tty.out" </dev/null 2>&1 || true
  export NO_COLOR=1
  /usr/bin/python3 - "$SANDBOX/tty.out" <<'EOF' || fail "colour on a terminal"
import sys
data = open(sys.argv[1], "rb").read()
assert b"\x1b[33mcommit " in data, data[:200]
assert b"\x1b]0;" not in data and b"\x07" not in data, data
assert b"^[]0;pwned^G" in data, data
EOF
fi
echo ok
