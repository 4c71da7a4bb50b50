#!/usr/bin/env bash
# Ctrl-C while a turn's earlier tasks run: 'skl correct' stops within seconds (it used to wait for
# every earlier task to finish, up to their time limits), says it was interrupted, records nothing,
# and the session goes on from the turn before. The corrected skill spins for ever on the earlier
# task's scene (two blocks) and works on the session's own (three), so the turn's own rollout ends
# and its earlier task is what Ctrl-C meets.
source "$(dirname "$0")/lib.sh"
export XDG_CONFIG_HOME="$SANDBOX/xdg"
unset SKL_LLM_MODEL SKL_LLM_BASE_URL SKL_LLM_API_KEY OPENAI_API_KEY SKL_EMBED_MODEL SKL_LLM_PROVIDER SKL_LLM_CASSETTE SKL_LLM_TIMEOUT_SEC

/usr/bin/python3 - "$SANDBOX/script.json" <<'PY'
import json, os, sys
sys.path.insert(0, os.path.join(os.environ["SKL_SOURCE_DIR"], "tests", "support"))
from place_next_to import answer
steps = [
  {"match": "Task: put the red block right of the blue block", "content": answer('place_next_to(by["red"], by["blue"])')},
  {"match": "Task: put the green block right of the red block", "content": answer('place_next_to(by["green"], by["red"])')},
  {"match": "The user's correction: spin", "content": answer('place_next_to(by["green"], by["red"])', spin=True, prose=False)},
]
json.dump({"steps": steps}, open(sys.argv[1], "w"))
PY
start_llm_server "$SANDBOX"
new_teaching_repo
expect_ok skl teach place_next_to --task "put the red block right of the blue block" --scene "1 red block, 1 blue block" --seed 1
expect_ok skl accept
expect_ok skl teach place_next_to --task "put the green block right of the red block" --scene "1 red block, 1 blue block, 1 green block"
SESSION=$(cat .git/skl/session)
BEFORE=$(git rev-parse "refs/skl/sessions/$SESSION")

"$SKL" correct "spin" >"$SANDBOX/out" 2>"$SANDBOX/err" &
PID=$!
on_exit "kill -9 $PID 2>/dev/null"
for _ in $(seq 600); do grep -q "running the skill's earlier tasks" "$SANDBOX/err" && break; kill -0 $PID 2>/dev/null || break; sleep 0.1; done
contains "$(cat "$SANDBOX/err")" "running the skill's earlier tasks" "the turn reached its earlier tasks"
sleep 1
kill -INT $PID
# It ends by itself; a stop that still waited for the earlier task would take its 120 s limit.
for _ in $(seq 300); do kill -0 $PID 2>/dev/null || break; sleep 0.1; done
kill -0 $PID 2>/dev/null && fail "skl correct still runs 30 s after Ctrl-C"
RC=0; wait $PID || RC=$?
[ "$RC" -ne 0 ] || fail "an interrupted turn exits non-zero"
contains "$(cat "$SANDBOX/err")" "interrupted"
equals "$(git rev-parse "refs/skl/sessions/$SESSION")" "$BEFORE" "nothing recorded"
expect_ok skl status
contains "$OUT" "turn 1  generate"
not_contains "$OUT" "turn 2"
