# skl teach's interactive loop in a terminal (a pty, driven with Python's pty module): one key
# chooses without Enter, words are still read as a line, '?' and unknown keys, 'q' leaves the
# session open (so does Ctrl-D), and the terminal's settings are back as they were after a normal
# end and after SIGINT at the prompt.
source "$(dirname "$0")/lib.sh"
export XDG_CONFIG_HOME="$SANDBOX/xdg"
unset SKL_LLM_MODEL SKL_LLM_BASE_URL SKL_LLM_API_KEY OPENAI_API_KEY SKL_EMBED_MODEL SKL_LLM_PROVIDER SKL_LLM_CASSETTE SKL_LLM_TIMEOUT_SEC

/usr/bin/python3 - "$SANDBOX/script.json" <<'PY'
import json, sys
def answer(gap, mark, task):
    return f'''```python
def place_next_to(obj, ref, gap={gap}):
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
# The busy loop makes the task, once accepted, slow enough as an earlier task that the loop shows
# the turn while it still runs.
T1 = '_ = sum(range(50_000_000))\nplace_next_to(by["red"], by["blue"])'
steps = [
  {"match": "The user's correction: take all the time you need", "fault": "delay", "seconds": 60,
   "content": answer(0.02, "too-late", T1)},
  {"match": "The user's correction: leave only a 1 cm gap", "content": answer(0.01, "keyed-fix", T1), "repeat": 3},
  {"match": "Task: put the red block right of the blue block", "content": answer(0.05, "keyed-first", T1), "repeat": 6},
]
json.dump({"steps": steps}, open(sys.argv[1], "w"))
PY
start_llm_server "$SANDBOX"

new_teaching_repo

# drive.py SCENARIO: runs skl teach on a pty and plays one scenario; exits non-zero with what it
# saw when the terminal does not behave.
cat >"$SANDBOX/drive.py" <<'PY'
import os, select, signal, subprocess, sys, termios, time
skl, scenario = os.environ["SKL"], sys.argv[1]
master, slave = os.openpty()
before = termios.tcgetattr(slave)
p = subprocess.Popen([skl, "teach", "place_next_to", "--task", "put the red block right of the blue block",
                      "--scene", "1 red block, 1 blue block", "--seed", "1"],
                     stdin=slave, stdout=slave, stderr=slave, start_new_session=True)
seen = b""
def expect(text, timeout=120):
    global seen
    end = time.time() + timeout
    while text.encode() not in seen:
        left = end - time.time()
        if left <= 0 or p.poll() is not None and not select.select([master], [], [], 0)[0]:
            sys.exit(f"FAIL: did not see {text!r}; the terminal showed:\n{seen.decode(errors='replace')}")
        r, _, _ = select.select([master], [], [], min(left, 0.2))
        if r:
            try: seen += os.read(master, 65536)
            except OSError: pass
    at = seen.index(text.encode()) + len(text)
    out, seen = seen[:at], seen[at:]
    return out.decode(errors="replace")
def lflag(): return termios.tcgetattr(slave)[3]
def restored():
    now = termios.tcgetattr(slave)
    if now != before: sys.exit(f"FAIL: the terminal's settings were not restored: {before} -> {now}")
prompt = "[?] help > "
expect("turn 1 (generate)")
shown = expect(prompt)
time.sleep(0.3)
if lflag() & (termios.ICANON | termios.ECHO): sys.exit("FAIL: the prompt does not read single keys (ICANON or ECHO on)")
if scenario == "keys":
    os.write(master, b"z")                       # unknown: said, asked again
    expect("no choice for that key"); expect(prompt)
    os.write(master, b"?")                       # help, without Enter
    expect("abandon: close the session"); expect(prompt)
    os.write(master, b"c")                       # correct: one key, then the words as a line
    expect("correction: ")
    time.sleep(0.2)
    if not lflag() & termios.ICANON: sys.exit("FAIL: the correction is not read as a line")
    os.write(master, b"leave only a 1 cm gap\n")
    out = expect("turn 2 (correct)")
    expect("+    # keyed-fix"); expect(prompt)
    os.write(master, b"q")                       # quit: the session stays open
    expect("stays open")
    if p.wait(60) != 0: sys.exit(f"FAIL: skl exited {p.returncode} after q")
    restored()
elif scenario == "sigint":
    expect("turn 1 recorded at"); expect(prompt)  # the turn is committed: interrupt at the prompt itself
    time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    if p.wait(60) != -signal.SIGINT: sys.exit(f"FAIL: skl ended with {p.returncode}, not by SIGINT")
    restored()
elif scenario == "interrupt":
    # Ctrl-C while the LLM answers a correction: that turn is cancelled, the loop goes on.
    expect("turn 1 recorded at"); expect(prompt)
    os.write(master, b"c"); expect("correction: ")
    time.sleep(0.2)
    os.write(master, b"take all the time you need\n")
    time.sleep(1.5)
    p.send_signal(signal.SIGINT)
    out = expect("interrupted", timeout=20)
    expect(prompt, timeout=20)
    if p.poll() is not None: sys.exit(f"FAIL: skl ended ({p.returncode}) instead of going on")
    os.write(master, b"q")
    expect("stays open")
    if p.wait(60) != 0: sys.exit(f"FAIL: skl exited {p.returncode} after q")
    restored()
elif scenario == "ctrl-d":
    os.write(master, b"\x04")                     # Ctrl-D, end of input: as q
    expect("stays open")
    if p.wait(60) != 0: sys.exit(f"FAIL: skl exited {p.returncode} at the end of input")
    restored()
elif scenario == "background":
    # The turn is on the screen while its earlier task runs; q waits for it, which is committed.
    if "earlier tasks with this version: running…" not in shown or "PASS" in shown:
        sys.exit(f"FAIL: the turn was not shown before its earlier tasks ran:\n{shown}")
    os.write(master, b"q")
    rest = expect("stays open")
    for a, b in [("PASS  place_next_to", "earlier tasks with this version: 1 of 1 pass"),
                 ("earlier tasks with this version: 1 of 1 pass", "turn 1 recorded at"),
                 ("turn 1 recorded at", "stays open")]:
        if a not in rest or b not in rest or rest.index(a) > rest.index(b):
            sys.exit(f"FAIL: expected {a!r} before {b!r}:\n{rest}")
    if p.wait(60) != 0: sys.exit(f"FAIL: skl exited {p.returncode}")
    restored()
elif scenario == "kill":
    # Killed while a later turn's earlier tasks run: nothing of that turn is recorded.
    expect("turn 1 recorded at"); expect(prompt)
    os.write(master, b"c"); expect("correction: ")
    time.sleep(0.2)
    os.write(master, b"leave only a 1 cm gap\n")
    expect("turn 2 (correct)"); expect("running…")
    p.kill(); p.wait(60)
print("ok")
PY

run /usr/bin/python3 "$SANDBOX/drive.py" keys
[ "$RC" -eq 0 ] || fail "keys: $OUT $ERR"
expect_ok skl status
contains "$OUT" "turn 2  correct  ran  leave only a 1 cm gap" "the keyed correction is a turn"
equals "$(git for-each-ref refs/skl/sessions/ | wc -l | tr -d ' ')" "1"

run /usr/bin/python3 "$SANDBOX/drive.py" sigint
[ "$RC" -eq 0 ] || fail "sigint: $OUT $ERR"
expect_ok skl fsck
expect_ok skl status
contains "$OUT" "turn 1  generate  ran" "the session interrupted at the prompt keeps its first turn"

run /usr/bin/python3 "$SANDBOX/drive.py" ctrl-d
[ "$RC" -eq 0 ] || fail "ctrl-d: $OUT $ERR"
equals "$(git for-each-ref refs/skl/sessions/ | wc -l | tr -d ' ')" "3"

run /usr/bin/python3 "$SANDBOX/drive.py" interrupt
[ "$RC" -eq 0 ] || fail "interrupt: $OUT $ERR"
expect_ok skl fsck
expect_ok skl status
contains "$OUT" "turn 1  generate  ran" "the interrupted correction leaves the session"
not_contains "$OUT" "take all the time you need" "an interrupted turn is not recorded"
equals "$(git for-each-ref refs/skl/sessions/ | wc -l | tr -d ' ')" "4"

# ---- the earlier tasks run while the turn is read ----
expect_ok skl accept
run /usr/bin/python3 "$SANDBOX/drive.py" background
[ "$RC" -eq 0 ] || fail "background: $OUT $ERR"
expect_ok skl status
contains "$OUT" "turn 1  generate  ran, prior 1/1" "the turn's commit holds its earlier tasks' results"
run /usr/bin/python3 "$SANDBOX/drive.py" kill
[ "$RC" -eq 0 ] || fail "kill: $OUT $ERR"
expect_ok skl fsck
expect_ok skl status
equals "$(grep -c '^  turn ' <<<"$OUT")" "1" "the killed turn added nothing"
expect_ok skl correct "leave only a 1 cm gap"
contains "$OUT" "turn 2 (correct)" "the session goes on after the kill"
contains "$OUT" "earlier tasks with this version: 0 of 1 pass" "its 1 cm gap fails the accepted 5 cm task"
