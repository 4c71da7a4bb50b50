#!/usr/bin/env bash
# A whole teaching session from the workbench's page, in headless Chromium driven through Debian's
# chromedriver (tests/web/teach_in_browser.py), against the loopback LLM server with scripted
# answers: start a session from the form, correct it, cancel a slow hint, step back on the
# timeline, accept and find the commit in History. Then a second task whose first attempt breaks
# the first (the refused accept names it), its code edited in the page and rerun, two candidates
# side by side, pick one, accept; a third accepted past what it breaks; the Tests page runs every
# task with jittered trials and shows the failures' pictures and diagnostics; the skill's
# behavioural diff; a fourth session abandoned; History's graph and branches. With
# SKL_WORKBENCH_SHOTS=DIR the teaching screenshots of docs/WORKBENCH.md are written there.
source "$(dirname "$0")/lib.sh"
[ -x /usr/bin/chromedriver ] || fail "no /usr/bin/chromedriver: scripts/install-deps.sh installs Debian's chromium-driver"
export XDG_CONFIG_HOME="$SANDBOX/xdg"
unset SKL_LLM_MODEL SKL_LLM_BASE_URL SKL_LLM_API_KEY OPENAI_API_KEY SKL_EMBED_MODEL SKL_LLM_PROVIDER SKL_LLM_CASSETTE SKL_LLM_TIMEOUT_SEC

/usr/bin/python3 - "$SANDBOX/script.json" <<'PY'
import json, os, sys
sys.path.insert(0, os.path.join(os.environ["SKL_SOURCE_DIR"], "tests", "support"))
from place_next_to import answer as scripted
def answer(gap, mark, task):
    return scripted(task, gap=gap, mark=mark)
T1 = 'place_next_to(by["red"], by["blue"])'
T2 = 'place_next_to(by["green"], by["red"])'
T3 = 'place_next_to(by["blue"], by["green"])'
steps = [
  {"match": "Task: put the red block right of the blue block", "content": answer(0.05, "first", T1)},
  {"match": "The user's correction: leave only a 1 cm gap", "content": answer(0.01, "fixed", T1), "repeat": 2},
  {"match": "slow please", "fault": "delay", "seconds": 30, "content": "late"},
  {"match": "Task: put the green block right of the red block", "content": answer(0.03, "breaks-task-1", T2)},
  {"match": "Task: put the blue block right of the green block", "content": answer(0.03, "breaks-again", T3)},
  {"match": "Task: put the red block right of the green block", "content": answer(0.01, "fourth", 'place_next_to(by["red"], by["green"])')},
  {"match": "Write the complete function", "contents": [answer(0.01, "cand-1", T2), answer(0.011, "cand-2", T2)]},
]
json.dump({"steps": steps}, open(sys.argv[1], "w"))
PY
start_llm_server "$SANDBOX"
new_teaching_repo
REPO=$PWD

"$SKL" serve --no-open --port 0 >"$SANDBOX/serve.out" 2>"$SANDBOX/serve.err" &
PID=$!
on_exit "kill $PID 2>/dev/null"
for _ in $(seq 100); do grep -q token= "$SANDBOX/serve.out" 2>/dev/null && break; sleep 0.05; done
URL=$(grep -o 'http://127.0.0.1:[0-9]*/?token=[0-9a-f]*' "$SANDBOX/serve.out") || fail "no URL printed: $(cat "$SANDBOX/serve.out" "$SANDBOX/serve.err")"

/usr/bin/python3 "$SKL_SOURCE_DIR/tests/web/teach_in_browser.py" "$URL" "$REPO" "${SKL_WORKBENCH_SHOTS:-}" \
  || fail "the teaching session in the browser failed; the server said: $(tail -20 "$SANDBOX/serve.err")"

# What the page did is what the CLI sees: two accepted tasks, the sessions' turns as commits.
expect_ok skl task list
contains "$OUT" "put the red block right of the blue block"
contains "$OUT" "put the green block right of the red block"
expect_ok skl session list
contains "$OUT" "accepted"
expect_ok skl op log
contains "$OUT" "accept"
kill -INT $PID
wait $PID || fail "skl serve exited $?"
