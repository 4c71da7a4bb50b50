# skl propose with the LLM (SPEC §3, §4, §7), against the scripted OpenAI-compatible server
# tests/support/llm_server.py on 127.0.0.1: the header the model writes is committed with the
# Skl-Model and Skl-Prompt trailers and the whole exchange in transcripts/; similar skills are shown
# first; a malformed answer is re-asked once, naming the problem; unusable answers and a failing
# service commit nothing; --name and --refine; and the hand-written --header path still works.
source "$(dirname "$0")/lib.sh"
export XDG_CONFIG_HOME="$SANDBOX/xdg"
unset SKL_LLM_MODEL SKL_LLM_BASE_URL SKL_LLM_API_KEY OPENAI_API_KEY SKL_EMBED_MODEL SKL_LLM_PROVIDER SKL_LLM_CASSETTE SKL_LLM_TIMEOUT_SEC

new_repo
expect_ok skl config llm.model m1
expect_ok skl config llm.max_attempts 2
expect_ok skl config llm.timeout_sec 10

# serve NAME ANSWER...: a fresh server answering the chat requests with these texts in order (then
# 500); its port goes into llm.base_url; LOG is its request log. serve_script NAME JSON: any script.
SERVER=
serve_script() {
  local dir="$SANDBOX/server-$1"
  mkdir -p "$dir"
  printf '%s\n' "$2" >"$dir/script.json"
  start_llm_server "$dir"
  expect_ok skl config llm.base_url "$LLM_URL"
  LOG="$dir/requests.jsonl"
}
serve() {
  local name=$1
  shift
  serve_script "$name" "$(/usr/bin/python3 -c 'import json, sys; print(json.dumps({"steps": [{"content": a} for a in sys.argv[1:]]}))' "$@")"
}
requests() { [ -f "$LOG" ] && wc -l <"$LOG" | tr -d ' ' || echo 0; }
# trailer KEY: the values of a trailer of HEAD, one per line.
trailer() { git log -1 --format=%B | git interpret-trailers --parse | sed -n "s/^$1: //p"; }
commits() { git rev-list --count HEAD; }

fence='```'
header_answer() { # header_answer NAME DOC [PARAMS]: a well-formed answer
  printf 'Here is the header.\n\n%spython\ndef %s(%s) -> None:\n    """%s\n\n    Args:\n        block: the block to move.\n        reference: the block to put it next to.\n    """\n    pass\n%s\n' \
    "$fence" "$1" "${3:-block: TaskObject, reference: TaskObject, gap: float = 0.005}" "$2" "$fence"
}

# An existing skill, written by hand: the --header path keeps working, and it is "similar".
printf 'def move_block(obj, target):\n    """Move a block next to a target block."""\n' >../move_block.py
expect_ok skl propose move_block --header ../move_block.py -m "needed for stacking"
contains "$OUT" "propose move_block: needed for stacking"
equals "$(trailer Skl-Model)" "" "Skl-Model of a hand-written header"

# --- Success without a terminal: similar skills first, the header committed with its provenance.
serve ok "$(header_answer place_block_next_to "Place a block next to a reference block.")"
n=$(commits)
run skl propose "place one block next to another" </dev/null
[ "$RC" -eq 0 ] || { echo "$ERR" >&2; fail "propose exited $RC"; }
contains "$ERR" "similar skills: move_block — Move a block next to a target block. (" "stderr"
contains "$OUT" "def place_block_next_to(block: TaskObject, reference: TaskObject, gap: float = 0.005) -> None:"
contains "$OUT" "propose place_block_next_to: place one block next to another"
equals "$(commits)" "$((n + 1))" "commits after propose"
equals "$(requests)" "1" "requests"
msg=$(git log -1 --format=%B)
contains "$msg" "Skl-Event: propose"
contains "$msg" "Skl-Skill: place_block_next_to"
contains "$msg" "Skl-Model: m1"
grep -qE '^Skl-Prompt: [0-9a-f]{64}$' <<<"$msg" || fail "no Skl-Prompt trailer with a SHA-256: $msg"
stat=$(git show HEAD --stat=300 --format=)
contains "$stat" "skills/place_block_next_to.py"
contains "$stat" "transcripts/propose-place_block_next_to-"
transcript=$(git show HEAD --name-only --format= | grep '^transcripts/')
grep -qE '^transcripts/propose-place_block_next_to-[0-9a-f]{16}\.json$' <<<"$transcript" || fail "transcript path: $transcript"
# The source is the header: def line and docstring, the model's `pass` dropped.
src=$(git show HEAD:skills/place_block_next_to.py)
contains "$src" '    """Place a block next to a reference block.'
not_contains "$src" "pass"
expect_ok skl show place_block_next_to
contains "$OUT" "proposed"
# The request: the description and the existing headers; the transcript: everything said.
/usr/bin/python3 - "$LOG" "$(git show "HEAD:$transcript")" "$(trailer Skl-Prompt)" <<'EOF'
import json, sys
reqs = [json.loads(l) for l in open(sys.argv[1])]
user = reqs[0]["body"]["messages"][-1]["content"]
assert "place one block next to another" in user and "def move_block(obj, target):" in user, user
assert reqs[0]["body"]["model"] == "m1", reqs[0]
t = json.loads(sys.argv[2])
assert t["format_version"] == 1 and t["event"] == "propose" and t["skill"] == "place_block_next_to", t
assert t["model"] == "m1" and t["edited"] is False, t
(step,) = t["steps"]
assert step["family"] == "header_generation" and step["rendered_sha256"] == sys.argv[3], step
assert len(step["family_sha256"]) == 64 and step["reask_problems"] == "", step
(ex,) = step["exchanges"]
assert ex["messages"] == reqs[0]["body"]["messages"], (ex["messages"], reqs[0]["body"]["messages"])
assert "def place_block_next_to(" in ex["answer"], ex
c = ex["call"]
assert c["attempts"] == 1 and c["model"] == "m1" and c["latency_ms"] >= 0 and len(c["request_fingerprint"]) == 64, c
assert c["usage"]["total_tokens"] > 0, c
EOF
# Canonical JSON, and a repository fsck accepts.
[ "$(git show "HEAD:$transcript" | /usr/bin/python3 -c 'import json, sys; print(json.dumps(json.load(sys.stdin), indent=2, sort_keys=True, ensure_ascii=False))')" = "$(git show "HEAD:$transcript")" ] ||
  fail "the transcript is not canonical JSON"
expect_ok skl fsck

# --- --name overrides the generated name; --json.
serve name "$(header_answer stack_on "Put a block on top of another block.")"
expect_ok skl propose "put a block on top of another" --name put_on_top --no-input --json
/usr/bin/python3 - "$OUT" <<'EOF'
import json, sys
r = json.loads(sys.argv[1])
assert r["name"] == "put_on_top" and r["model"] == "m1", r
assert r["header"].startswith("def put_on_top(block: TaskObject"), r
assert r["transcript"].startswith("transcripts/propose-put_on_top-") and len(r["commit"]) == 40, r
EOF
contains "$(git show HEAD:skills/put_on_top.py)" "def put_on_top("
equals "$(trailer Skl-Skill)" "put_on_top" "Skl-Skill with --name"
# A --name that is taken: refused before any call.
serve taken "$(header_answer x "X.")"
snapshot_repo
expect_rc 2 skl propose "again" --name put_on_top --no-input
contains "$ERR" "error: a skill named 'put_on_top' already exists"
equals "$(requests)" "0" "requests for a taken --name"
same_repo

# --- A malformed first answer: one re-ask naming the problem, then the good answer is committed.
bad="$fence"'python
def stack_blocks(blocks):
    pass
'"$fence"
serve reask "$bad" "$(header_answer stack_blocks "Stack the blocks in the order given." "blocks: list")"
expect_ok skl propose "stack blocks" --no-input
contains "$ERR" "asking once more"
equals "$(requests)" "2" "requests with a re-ask"
contains "$(git show HEAD:skills/stack_blocks.py)" '"""Stack the blocks in the order given.'
/usr/bin/python3 - "$LOG" "$(git show "HEAD:$(git show HEAD --name-only --format= | grep '^transcripts/')")" <<'EOF'
import json, sys
first, second = [json.loads(l)["body"]["messages"] for l in open(sys.argv[1])]
assert second[:len(first)] == first, "the re-ask does not continue the conversation"
assert second[-2]["role"] == "assistant" and "def stack_blocks(blocks):" in second[-2]["content"], second[-2]
assert second[-1]["role"] == "user" and "has no docstring" in second[-1]["content"], second[-1]
t = json.loads(sys.argv[2])
(step,) = t["steps"]
assert len(step["exchanges"]) == 2 and "has no docstring" in step["reask_problems"], step
assert step["exchanges"][1]["messages"] == second and "Stack the blocks" in step["exchanges"][1]["answer"], step
EOF

# --- Garbage twice: nothing committed, exit 1, the problems named.
serve garbage "Sorry, I cannot help with that." "I really cannot."
snapshot_repo
expect_rc 1 skl propose "wave at the camera" --no-input
contains "$ERR" "error: the model's answer could not be used, even after one re-ask"
contains "$ERR" "nothing was committed"
equals "$(requests)" "2" "requests for garbage"
same_repo
[ -z "$(git status --porcelain)" ] || fail "garbage left files: $(git status --porcelain)"

# --- A refused API key (401): exit 3, nothing committed, the key not shown.
serve_script key '{"api_key": "sk-right-0000", "default": {"content": "unused"}}'
snapshot_repo
expect_rc 3 env SKL_LLM_API_KEY=sk-wrong-123456 "$SKL" propose "wave at the camera" --no-input
contains "$ERR" "error: the LLM call failed: the API key was refused by"
contains "$ERR" "nothing was committed"
not_contains "$OUT$ERR" "sk-wrong-123456"
equals "$(requests)" "1" "requests on 401"
same_repo

# --- Nothing listening: exit 3 after the retries.
stop_llm_server
expect_ok skl config llm.base_url "http://127.0.0.1:$(free_port)/v1"
snapshot_repo
expect_rc 3 skl propose "wave at the camera" --no-input
contains "$ERR" "error: the LLM call failed: cannot connect to"
same_repo

# --- Ctrl-C while waiting for the answer: exit 130, nothing committed.
serve_script slow '{"default": {"fault": "delay", "seconds": 30, "content": "unused"}}'
snapshot_repo
"$SKL" propose "wave at the camera" --no-input >"$SANDBOX/int.out" 2>"$SANDBOX/int.err" </dev/null &
pid=$!
for _ in $(seq 200); do [ "$(requests)" -ge 1 ] && break; sleep 0.05; done
[ "$(requests)" -ge 1 ] || { kill "$pid"; fail "propose's request never reached the server"; }
kill -INT "$pid"
set +e
wait "$pid"
rc=$?
set -e
equals "$rc" "130" "exit status after Ctrl-C"
contains "$(cat "$SANDBOX/int.err")" "error: interrupted; nothing was committed"
same_repo

# --- In a terminal: [r]efine in words, [e]dit in $EDITOR, then [a]ccept; or [q]uit.
# tty_propose INPUT... -- ARGS: skl propose ARGS with a pseudo-terminal as stdin, typing INPUT lines.
tty_propose() {
  local inputs=()
  while [ "$1" != "--" ]; do inputs+=("$1"); shift; done
  shift
  set +e
  /usr/bin/python3 - "$SKL" "${#inputs[@]}" "${inputs[@]}" "$@" >"$SANDBOX/.out" 2>"$SANDBOX/.err" <<'PY'
import os, pty, subprocess, sys
skl, n = sys.argv[1], int(sys.argv[2])
inputs, args = sys.argv[3:3 + n], sys.argv[3 + n:]
master, slave = pty.openpty()
p = subprocess.Popen([skl, "propose"] + args, stdin=slave, stdout=sys.stdout, stderr=sys.stderr)
os.close(slave)
for line in inputs:
    os.write(master, (line + "\n").encode())
try:
    sys.exit(p.wait(timeout=120))
finally:
    os.close(master)
PY
  RC=$?
  set -e
  OUT=$(cat "$SANDBOX/.out")
  ERR=$(cat "$SANDBOX/.err")
}
gentle="$fence"'python
def grab_block(block: TaskObject, gentle: bool = True) -> None:
    """Grab a block from above, gently by default.

    Args:
        block: the block to grab.
        gentle: approach slowly.
    """
    pass
'"$fence"
serve tty "$(header_answer grab_block "Grab a block from above." "block: TaskObject")" "$gentle"
n=$(commits)
export EDITOR="sed -i s/gently/softly/"
tty_propose r "make it gentle by default" e a -- "grab a block from above"
unset EDITOR
[ "$RC" -eq 0 ] || { echo "$OUT"; echo "$ERR" >&2; fail "interactive propose exited $RC"; }
contains "$ERR" "[a]ccept, [r]efine, [e]dit, [q]uit? "
contains "$OUT" "Grab a block from above."
contains "$OUT" "propose grab_block: grab a block from above"
equals "$(commits)" "$((n + 1))" "commits after an interactive propose"
equals "$(trailer Skl-Prompt | wc -l | tr -d ' ')" "2" "Skl-Prompt trailers (generation and refinement)"
contains "$(git show HEAD:skills/grab_block.py)" '"""Grab a block from above, softly by default.'
/usr/bin/python3 - "$LOG" "$(git show "HEAD:$(git show HEAD --name-only --format= | grep '^transcripts/')")" <<'EOF'
import json, sys
reqs = [json.loads(l)["body"]["messages"] for l in open(sys.argv[1])]
assert len(reqs) == 2 and "make it gentle by default" in reqs[1][-1]["content"], reqs
assert "def grab_block(block: TaskObject) -> None:" in reqs[1][-1]["content"], reqs[1]
t = json.loads(sys.argv[2])
assert [s["family"] for s in t["steps"]] == ["header_generation", "header_refinement"], t
assert t["edited"] is True, t
EOF
[ -z "$(ls -A .git/skl/propose 2>/dev/null)" ] || fail "the edited file was not removed: $(ls .git/skl/propose)"
# [q]uit: nothing committed, exit 1.
serve tty-quit "$(header_answer wave "Wave the arm." "times: int = 1")"
snapshot_repo
tty_propose q -- "wave the arm"
equals "$RC" "1" "exit status after [q]uit"
contains "$ERR" "nothing was committed"
same_repo

# --- --refine on an implemented skill: a new header, the body kept, event refine-header.
cat >../move_block_impl.py <<'EOF'
def move_block(obj, target):
    """Move a block next to a target block."""
    p = get_position(target)
    move_to(p)
EOF
expect_ok skl edit move_block --file ../move_block_impl.py -m "first body"
serve refine "$fence"'python
def move_block(obj, target, gap_mm: float = 5.0):
    """Move a block next to a target block, gap_mm apart.

    Args:
        gap_mm: the gap between the two blocks, in mm.
    """
    pass
'"$fence"
expect_ok skl propose --refine move_block "add a gap parameter, default 5 mm"
contains "$OUT" "refine-header move_block: add a gap parameter, default 5 mm"
equals "$(trailer Skl-Event)" "refine-header" "event of --refine"
equals "$(trailer Skl-Model)" "m1" "Skl-Model of --refine"
grep -qE '^[0-9a-f]{64}$' <<<"$(trailer Skl-Prompt)" || fail "Skl-Prompt of --refine"
contains "$(git show HEAD --stat=300 --format=)" "transcripts/refine-header-move_block-"
want='def move_block(obj, target, gap_mm: float = 5.0):
    """Move a block next to a target block, gap_mm apart.

    Args:
        gap_mm: the gap between the two blocks, in mm.
    """
    p = get_position(target)
    move_to(p)'
equals "$(git show HEAD:skills/move_block.py)" "$want" "source after --refine"
contains "$(git show HEAD:skills/move_block.json)" '"description": "Move a block next to a target block, gap_mm apart."'
/usr/bin/python3 - "$LOG" <<'EOF'
import json, sys
(req,) = [json.loads(l) for l in open(sys.argv[1])]
user = req["body"]["messages"][-1]["content"]
assert 'def move_block(obj, target):\n    """Move a block next to a target block."""' in user, user
assert "add a gap parameter, default 5 mm" in user and "get_position" not in user, user
EOF
# --refine on a proposed skill: the source is the new header.
serve refine-proposed "$(header_answer stack_blocks "Stack the blocks, largest first." "blocks: list, largest_first: bool = True")"
expect_ok skl propose --refine stack_blocks "largest first by default"
equals "$(git show HEAD:skills/stack_blocks.py)" 'def stack_blocks(blocks: list, largest_first: bool = True) -> None:
    """Stack the blocks, largest first.

    Args:
        block: the block to move.
        reference: the block to put it next to.
    """' "source of a refined proposed skill"
# A refinement that renames the skill is refused: renaming is skl mv.
serve rename "$(header_answer heap_blocks "Heap the blocks." "blocks: list")"
snapshot_repo
expect_rc 1 skl propose --refine stack_blocks "call it heap_blocks"
contains "$ERR" "error: the new header renames 'stack_blocks' to 'heap_blocks'; nothing was changed"
contains "$ERR" "hint: rename a skill with 'skl mv stack_blocks heap_blocks'"
same_repo
# An unknown skill: no call.
serve unknown "$(header_answer x "X.")"
expect_rc 2 skl propose --refine no_such_skill "anything"
contains "$ERR" "error: no skill named 'no_such_skill'"
equals "$(requests)" "0" "requests for an unknown skill"

# --- Usage: --header and --name/--refine exclude each other; an empty description.
expect_rc 2 skl propose x --header ../move_block.py --name y
expect_rc 2 skl propose x --header ../move_block.py --refine y
expect_rc 2 skl propose "  " --no-input
contains "$ERR" "error: the description is empty"

echo ok
