#!/usr/bin/env bash
# skl serve in a real browser: headless Chromium opens the demo repository's workbench through the
# printed URL (token → cookie), draws the library, a skill, a teaching session with its turn played
# back in 3D (WebGL through SwiftShader), and the history; curl checks the refusals; the page
# follows a change made by the CLI; Ctrl-C stops the server. With SKL_WORKBENCH_SHOTS=DIR the
# screenshots of docs/WORKBENCH.md are written there.
source "$(dirname "$0")/lib.sh"
CHROMIUM=${CHROMIUM:-/usr/bin/chromium}
[ -x "$CHROMIUM" ] || fail "no $CHROMIUM: scripts/install-deps.sh installs Debian's chromium"

# skl demo --serve: the demo, then its repository in the workbench (as a new user starts).
"$SKL" demo --serve --no-open "$SANDBOX/demo" >"$SANDBOX/serve.out" 2>"$SANDBOX/serve.err" &
PID=$!
on_exit "kill $PID 2>/dev/null"
for _ in $(seq 3000); do grep -q token= "$SANDBOX/serve.out" 2>/dev/null && break; kill -0 $PID 2>/dev/null || break; sleep 0.1; done
URL=$(grep -o 'http://127.0.0.1:[0-9]*/?token=[0-9a-f]*' "$SANDBOX/serve.out") || fail "no URL printed: $(cat "$SANDBOX/serve.out" "$SANDBOX/serve.err")"
contains "$(cat "$SANDBOX/serve.out")" "accept place_next_to" "the demo ran before serving"
cd "$SANDBOX/demo"
BASE=${URL%%/?token=*}
TOKEN=${URL##*token=}
equals "${#TOKEN}" "64" "the token's length"

# Without the token nothing is served; a foreign Origin cannot change anything.
equals "$(curl -s -o /dev/null -w '%{http_code}' "$BASE/api/library")" "401" "no token"
equals "$(curl -s -o /dev/null -w '%{http_code}' -H "X-Skl-Token: $TOKEN" -H 'Origin: http://evil.example' \
  -H 'Content-Type: application/json' -d '{}' "$BASE/api/undo")" "403" "a foreign origin"
HEAD_BEFORE=$(git rev-parse HEAD)

# The browser: the page draws itself from the JSON routes (the DOM after its scripts ran).
browse() {  # browse ROUTE [SCREENSHOT_NAME]: prints the DOM
  local args=(--headless=new --no-sandbox --disable-dev-shm-usage --use-gl=angle --use-angle=swiftshader
              --enable-unsafe-swiftshader --window-size=1300,1000 --virtual-time-budget=8000
              --user-data-dir="$SANDBOX/chrome")
  if [ -n "${SKL_WORKBENCH_SHOTS:-}" ] && [ -n "${2:-}" ]; then
    timeout 90 "$CHROMIUM" "${args[@]}" --screenshot="$SKL_WORKBENCH_SHOTS/$2.png" "$URL#/$1" >/dev/null 2>&1 || true
  fi
  timeout 90 "$CHROMIUM" "${args[@]}" --dump-dom "$URL#/$1" 2>/dev/null
}
DOM=$(browse library library)
contains "$DOM" 'data-skill="place_next_to"'
contains "$DOM" "put the blue block right of the green block"
contains "$DOM" 'data-view="library"'
DOM=$(browse skill/place_next_to skill)
contains "$DOM" 'id="versions"'
contains "$DOM" "put_first_on_second(get_object_pose(obj)"
contains "$DOM" '/api/task-picture?id=tk-'
SESSION=$("$SKL" session list --json | /usr/bin/python3 -c 'import json,sys; s=json.load(sys.stdin); s=s["sessions"] if isinstance(s, dict) else s; print(max(s, key=lambda x: x["turns"])["id"])')
DOM=$(browse "session/$SESSION" session)
contains "$DOM" 'id="timeline"'
contains "$DOM" "Change from turn"
# The 3D view: a canvas drawn from playback.json, more than one frame.
contains "$DOM" '<canvas'
FRAMES=$(grep -o 'data-frames="[0-9]*"' <<<"$DOM" | grep -o '[0-9]*') || fail "no 3D playback: $(grep -o 'id="rollout-gif"' <<<"$DOM")"
[ "$FRAMES" -gt 10 ] || fail "only $FRAMES frames"
# An earlier turn, chosen on the timeline's address.
DOM=$(browse "session/$SESSION/1")
contains "$DOM" "Turn 1: generate"
DOM=$(browse history history)
contains "$DOM" "accept place_next_to"
contains "$DOM" 'id="undo"'
equals "$(git rev-parse HEAD)" "$HEAD_BEFORE" "nothing changed by looking"

# A turn's files are read only from real directories under .skl/sessions: a turn directory that
# is a link to elsewhere (planted in the working tree) is refused, not followed.
turn_file() { curl -s -o /dev/null -w '%{http_code}' -H "X-Skl-Token: $TOKEN" "$BASE/api/turn-file?id=$SESSION&turn=1&file=end.png"; }
equals "$(turn_file)" "200" "turn 1's end picture"
mkdir -p "$SANDBOX/elsewhere" && cp ".skl/sessions/$SESSION/turn-1/end.png" "$SANDBOX/elsewhere/"
mv ".skl/sessions/$SESSION/turn-1" "$SANDBOX/turn-1.real" && ln -s "$SANDBOX/elsewhere" ".skl/sessions/$SESSION/turn-1"
equals "$(turn_file)" "403" "a linked turn directory"
rm ".skl/sessions/$SESSION/turn-1" && mv "$SANDBOX/turn-1.real" ".skl/sessions/$SESSION/turn-1"

# The CLI moves the repository: the state the page polls changes, the library shows it.
state() { curl -s -H "X-Skl-Token: $TOKEN" "$BASE/api/state" | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["state"])'; }
STATE=$(state)
printf 'def wave(times=1):\n    """Wave the arm."""\n    pass\n' >"$SANDBOX/h.py"
expect_ok skl propose wave --header "$SANDBOX/h.py"
[ "$(state)" != "$STATE" ] || fail "the state did not change after skl propose"
contains "$(browse library)" 'data-skill="wave"'

# Ctrl-C stops it, exit 0.
kill -INT $PID
wait $PID || fail "skl serve exited $?"
contains "$(cat "$SANDBOX/serve.err")" "stopped"
