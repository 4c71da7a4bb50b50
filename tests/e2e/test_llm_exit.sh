# One exit code for a failing LLM service in every command that calls it (issue 13 point 8,
# SPEC §3, skl(1) EXIT STATUS): a refused or missing key (401), an answer that is not JSON and a
# web page instead of the API are environment errors, exit 3, whether the command is propose,
# teach, correct, retry, hint, run, search with embeddings or doctor; and nothing is recorded.
source "$(dirname "$0")/lib.sh"
export XDG_CONFIG_HOME="$SANDBOX/xdg"
unset SKL_LLM_MODEL SKL_LLM_BASE_URL SKL_LLM_API_KEY OPENAI_API_KEY SKL_EMBED_MODEL SKL_LLM_PROVIDER SKL_LLM_CASSETTE SKL_LLM_TIMEOUT_SEC

TASK="put the red block right of the blue block"
SCENE="1 red block, 1 blue block"
mkdir -p "$SANDBOX/good"
/usr/bin/python3 - "$SANDBOX/good/script.json" <<'PY'
import json, sys
code = '''def place_next_to(obj, ref, gap=0.01):
    """Put obj on the right of ref (larger y), leaving `gap` metres between them."""
    p = get_object_pose(ref).position
    y = p.y + get_object_size(ref)[1] / 2 + gap + get_object_size(obj)[1] / 2
    put_first_on_second(get_object_pose(obj), Pose(Point3D(p.x, y, 0.1)))

objs = get_objects()
by = {o.color: o for o in objs}
place_next_to(by["red"], by["blue"])
'''
json.dump({"default": {"content": "```python\n" + code + "```\n"}}, open(sys.argv[1], "w"))
PY
start_llm_server "$SANDBOX/good"
new_teaching_repo

# use FAULT: a server that answers every request with FAULT; the repository talks to it.
use() {
  local dir="$SANDBOX/fault-$1"
  mkdir -p "$dir"
  case $1 in
    401) echo '{"default": {"fault": "status", "code": 401}}' >"$dir/script.json" ;;
    *) echo "{\"default\": {\"fault\": \"$1\"}}" >"$dir/script.json" ;;
  esac
  start_llm_server "$dir"
  expect_ok skl config llm.base_url "$LLM_URL"
}
# exit3 WHAT CMD...: CMD exits 3 with the fault's message, and changes no ref.
exit3() {
  local what=$1
  shift
  snapshot_repo
  expect_rc 3 "$@"
  contains "$ERR" "error: " "stderr of '$*'"
  contains "$ERR" "$what" "stderr of '$*'"
  not_contains "$ERR" "fatal:" "stderr of '$*'"
  same_repo
}
declare -A MESSAGE=(
  [401]="requires an API key (401)"
  [invalid_json]="sent a malformed answer: not JSON"
  [wrong_content_type]="sent a malformed answer: wrong content type 'text/html'"
)

# Before any session: teach, run, propose, doctor, search.
for fault in 401 invalid_json wrong_content_type; do
  use "$fault"
  m=${MESSAGE[$fault]}
  exit3 "$m" skl teach place_next_to --task "$TASK" --scene "$SCENE" --seed 1 --no-input
  equals "$(git for-each-ref refs/skl/sessions/ | wc -l | tr -d ' ')" "0" "sessions after a failed teach ($fault)"
  exit3 "$m" skl run "$TASK" --scene "$SCENE" --seed 1
  exit3 "$m" skl propose "wave at the camera" --no-input
  exit3 "not usable" skl doctor
  contains "$OUT" "$m" "doctor's account ($fault)"
  exit3 "$m" env SKL_EMBED_MODEL=e1 "$SKL" search "stack two blocks"
done

# An open session: correct, retry and hint fail alike and add no turn.
start_llm_server "$SANDBOX/good"
expect_ok skl config llm.base_url "$LLM_URL"
expect_ok skl teach place_next_to --task "$TASK" --scene "$SCENE" --seed 1 --no-input
turns() { skl status | grep -c '^  turn ' || true; }
N=$(turns)
[ "$N" -ge 1 ] || fail "the session has no turn"
for fault in 401 invalid_json wrong_content_type; do
  use "$fault"
  m=${MESSAGE[$fault]}
  exit3 "$m" skl correct "leave a 2 cm gap"
  exit3 "$m" skl retry
  exit3 "$m" skl hint "use place_next_to"
  equals "$(turns)" "$N" "turns after failed calls ($fault)"
done
echo ok
