# The LLM client of the real binary, through skl doctor and skl search, against the scripted
# OpenAI-compatible server tests/support/llm_server.py on 127.0.0.1: what the user sees, how many
# attempts reached the server (one line of its --log each), and that no call changes the repository.
#
# Retry policy (engine/llm.cpp, judge()): connection refused, reset, an empty reply, a truncated
# body, a timeout, 429 and 5xx are retried; 400, 401, 403, 404, invalid JSON and a wrong content
# type are not. Backoff has no setting (0.5 s base, with jitter), so llm.max_attempts is 2 here:
# every retried failure costs one wait of 0.25-0.5 s, or the Retry-After.
source "$(dirname "$0")/lib.sh"
export XDG_CONFIG_HOME="$SANDBOX/xdg"
unset SKL_LLM_MODEL SKL_LLM_BASE_URL SKL_LLM_API_KEY OPENAI_API_KEY SKL_EMBED_MODEL SKL_LLM_PROVIDER SKL_LLM_CASSETTE SKL_LLM_TIMEOUT_SEC

new_repo
expect_ok skl config llm.max_attempts 2
expect_ok skl config llm.timeout_sec 10
export SKL_LLM_MODEL=m1

# serve NAME SCRIPT: a fresh server answering from SCRIPT (JSON); sets SKL_LLM_BASE_URL and LOG.
SERVER=
serve() {
  local dir="$SANDBOX/server-$1"
  mkdir -p "$dir"
  printf '%s\n' "$2" >"$dir/script.json"
  start_llm_server "$dir"
  SKL_LLM_BASE_URL="$LLM_URL"
  export SKL_LLM_BASE_URL
  LOG="$dir/requests.jsonl"
}
# attempts [chat|embeddings]: the requests the server received (to that endpoint).
attempts() {
  [ -f "$LOG" ] || { echo 0; return; }
  case "${1:-}" in
    "") wc -l <"$LOG" | tr -d ' ' ;;
    *) grep -c "\"path\": \"/v1/$1" "$LOG" || true ;;
  esac
}
matches() { # matches TEXT ERE [what]
  grep -qE -- "$2" <<<"$1" || { echo "--- text was:" >&2; echo "$1" >&2; fail "${3:-text} does not match /$2/"; }
}
# doctor RC [ENV=VALUE...]: skl doctor exits RC; the repository's refs unchanged.
doctor() {
  local want=$1
  shift
  snapshot_repo
  expect_rc "$want" env "$@" "$SKL" doctor
  same_repo
}

# --- Success: base URL, models, latency and attempts of both endpoints.
serve ok '{"default": {"content": "ok", "dim": 8}}'
doctor 0 SKL_EMBED_MODEL=e1
contains "$OUT" "provider     openai"
contains "$OUT" "base URL     $SKL_LLM_BASE_URL    # env SKL_LLM_BASE_URL"
contains "$OUT" "API key      none (no Authorization header)"
matches "$OUT" "^chat         m1: ok, [0-9]+ ms, 1 attempt$"
matches "$OUT" "^embeddings   e1: ok, [0-9]+ ms, 1 attempt, dimension 8$"
equals "$ERR" "" "stderr of a usable service"
equals "$(attempts chat) $(attempts embeddings)" "1 1" "chat and embedding requests"
# The request doctor sends, and no Authorization header without a key.
/usr/bin/python3 - "$LOG" <<'EOF'
import json, sys
chat, emb = [json.loads(l) for l in open(sys.argv[1])]
assert chat["body"]["model"] == "m1" and chat["body"]["max_tokens"] == 5, chat
assert chat["body"]["messages"][-1]["content"] == "Reply with the single word: ok", chat
assert emb["body"] == {"model": "e1", "input": ["ok"]}, emb
assert "authorization" not in chat["headers"] and "authorization" not in emb["headers"], chat
EOF
expect_ok env SKL_EMBED_MODEL=e1 "$SKL" doctor --json
/usr/bin/python3 - "$OUT" <<'EOF'
import json, sys
r = json.loads(sys.argv[1])
assert r["chat"]["ok"] is True and r["chat"]["attempts"] == 1 and r["chat"]["answer"] == "ok", r
assert r["embeddings"]["ok"] is True and r["embeddings"]["dimension"] == 8 and r["embeddings"]["attempts"] == 1, r
assert r["chat"]["latency_ms"] >= 0 and r["embeddings"]["latency_ms"] >= 0, r
EOF

# --- Refusals are not retried: one attempt each, the problem in plain words, exit 3.
serve key '{"api_key": "sk-right-0000", "default": {"content": "ok"}}'
doctor 3 SKL_LLM_API_KEY=sk-wrong-123456
contains "$OUT" "API key      sk-…3456    # env SKL_LLM_API_KEY"
contains "$OUT" "chat         m1: unusable: the API key was refused by $SKL_LLM_BASE_URL (401): Incorrect API key provided."
contains "$ERR" "error: the LLM service is not usable"
contains "$ERR" "hint: check SKL_LLM_API_KEY or OPENAI_API_KEY, or the key in 'skl config'; see docs/LLM.md" "the call's own advice first"
not_contains "$OUT$ERR" "sk-wrong-123456"
equals "$(attempts)" "1" "attempts on 401"
grep -q '"authorization": "Bearer sk-wrong-123456"' "$LOG" || fail "the key was not sent as a Bearer token"

serve model '{"models": ["m1"], "default": {"content": "ok"}}'
doctor 3 SKL_LLM_MODEL=x
contains "$OUT" "chat         x: unusable: model 'x' not found at $SKL_LLM_BASE_URL (404)"
contains "$ERR" "hint: check the chat model (SKL_LLM_MODEL); $SKL_LLM_BASE_URL/models lists what the server offers"
equals "$(attempts)" "1" "attempts on 404"
# An unknown embedding model: chat works, embeddings do not.
serve embed-model '{"models": ["m1"], "default": {"content": "ok", "dim": 8}}'
doctor 3 SKL_EMBED_MODEL=nosuch-embed
matches "$OUT" "^chat         m1: ok, [0-9]+ ms, 1 attempt$"
contains "$OUT" "embeddings   nosuch-embed: unusable: model 'nosuch-embed' not found at $SKL_LLM_BASE_URL (404)"
contains "$ERR" "error: the LLM service is not usable for embeddings"
contains "$ERR" "hint: check the embedding model (SKL_EMBED_MODEL)"
equals "$(attempts chat) $(attempts embeddings)" "1 1" "attempts with an unknown embedding model"

serve bad-request '{"steps": [{"fault": "status", "code": 400, "message": "max_tokens is too large"}], "default": {"content": "ok"}}'
doctor 3
contains "$OUT" "chat         m1: unusable: $SKL_LLM_BASE_URL rejected the request (400): max_tokens is too large"
equals "$(attempts)" "1" "attempts on 400"
serve forbidden '{"steps": [{"fault": "status", "code": 403}], "default": {"content": "ok"}}'
doctor 3
contains "$OUT" "chat         m1: unusable: access denied by $SKL_LLM_BASE_URL (403): You are not allowed to sample from this model."
equals "$(attempts)" "1" "attempts on 403"

# --- Nothing listening: connection refused, retried, then a clear message.
stop_llm_server
port=$(free_port)
LOG="$SANDBOX/none.jsonl"
doctor 3 SKL_LLM_BASE_URL="http://127.0.0.1:$port/v1"
contains "$OUT" "chat         m1: unusable: cannot connect to http://127.0.0.1:$port/v1: connection refused (after 2 attempts)"
contains "$ERR" "error: the LLM service is not usable"

# --- Transient server errors are retried.
# 429 with Retry-After: 1 s; the backoff alone would wait at most 0.5 s, so a gap of 0.9 s or more
# between the two attempts in the server's log shows Retry-After was honoured (a lower bound only).
serve rate-limit '{"steps": [{"fault": "status", "code": 429, "retry_after": 1}], "default": {"content": "ok"}}'
doctor 0
matches "$OUT" "^chat         m1: ok, [0-9]+ ms, 2 attempts$"
equals "$(attempts)" "2" "attempts after a 429"
/usr/bin/python3 - "$LOG" <<'EOF' || fail "the retry after 429 did not wait for Retry-After"
import json, sys
t = [json.loads(l)["time"] for l in open(sys.argv[1])]
sys.exit(0 if t[1] - t[0] >= 0.9 else 1)
EOF
serve 500-once '{"steps": [{"fault": "status", "code": 500}], "default": {"content": "ok"}}'
doctor 0
matches "$OUT" "^chat         m1: ok, [0-9]+ ms, 2 attempts$"
equals "$(attempts)" "2" "attempts after a 500"
serve 503-once '{"steps": [{"fault": "status", "code": 503}], "default": {"content": "ok", "dim": 4}}'
doctor 0 SKL_EMBED_MODEL=e1
matches "$OUT" "^chat         m1: ok, [0-9]+ ms, 2 attempts$"
matches "$OUT" "^embeddings   e1: ok, [0-9]+ ms, 1 attempt, dimension 4$"
equals "$(attempts chat) $(attempts embeddings)" "2 1" "attempts after a 503"
# 500 every time: gives up after llm.max_attempts.
serve 500-always '{"default": {"fault": "status", "code": 500}}'
doctor 3
contains "$OUT" "chat         m1: unusable: $SKL_LLM_BASE_URL answered 500 Internal Server Error 2 times; giving up"
contains "$ERR" "error: the LLM service is not usable"
equals "$(attempts)" "2" "attempts with 500 every time (llm.max_attempts 2)"
expect_ok skl config llm.max_attempts 3
serve 500-always-3 '{"default": {"fault": "status", "code": 500}}'
doctor 3
contains "$OUT" "answered 500 Internal Server Error 3 times; giving up"
equals "$(attempts)" "3" "attempts with llm.max_attempts 3"
expect_ok skl config llm.max_attempts 2

# --- Broken answers: transport failures are retried, malformed answers are not.
serve reset '{"default": {"fault": "reset"}}'
doctor 3
contains "$OUT" "chat         m1: unusable: the connection to $SKL_LLM_BASE_URL was reset (after 2 attempts)"
equals "$(attempts)" "2" "attempts on a reset"
serve reset-once '{"steps": [{"fault": "reset"}], "default": {"content": "ok"}}'
doctor 0
matches "$OUT" "^chat         m1: ok, [0-9]+ ms, 2 attempts$"
equals "$(attempts)" "2" "attempts after one reset"
serve close '{"default": {"fault": "close"}}'
doctor 3
contains "$OUT" "chat         m1: unusable: $SKL_LLM_BASE_URL closed the connection without answering (after 2 attempts)"
equals "$(attempts)" "2" "attempts on an empty reply"
serve truncated '{"default": {"fault": "truncated"}}'
doctor 3
matches "$OUT" "^chat         m1: unusable: .* sent a truncated answer \([0-9]+ of [0-9]+ bytes\) \(after 2 attempts\)$"
equals "$(attempts)" "2" "attempts on a truncated body"
serve invalid-json '{"default": {"fault": "invalid_json"}}'
doctor 3
contains "$OUT" "chat         m1: unusable: $SKL_LLM_BASE_URL sent a malformed answer: not JSON (it begins '{\"choices\": [ this is not json')"
equals "$(attempts)" "1" "attempts on invalid JSON"
serve content-type '{"default": {"fault": "wrong_content_type"}}'
doctor 3
contains "$OUT" "chat         m1: unusable: $SKL_LLM_BASE_URL sent a malformed answer: wrong content type 'text/html'"
equals "$(attempts)" "1" "attempts on a wrong content type"

# --- A drip slower than llm.timeout_sec: a timeout, retried, then given up.
serve drip '{"default": {"fault": "drip", "interval": 0.3}}'
doctor 3 SKL_LLM_TIMEOUT_SEC=1
contains "$OUT" "chat         m1: unusable: $SKL_LLM_BASE_URL did not answer within 1 s (after 2 attempts)"
equals "$(attempts)" "2" "attempts on a drip"

# --- Ctrl-C during a long wait for the answer: prompt exit, interrupted, nothing changed.
serve slow '{"default": {"fault": "delay", "seconds": 30, "content": "ok"}}'
snapshot_repo
SKL_EMBED_MODEL=e1 "$SKL" doctor >"$SANDBOX/int.out" 2>"$SANDBOX/int.err" &
pid=$!
for _ in $(seq 100); do [ "$(attempts)" -ge 1 ] && break; sleep 0.05; done
[ "$(attempts)" -ge 1 ] || { kill "$pid"; fail "doctor's request never reached the server"; }
kill -INT "$pid"
# Prompt: well before the server's 30 s delay (the client polls for Ctrl-C every 50 ms).
for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
if kill -0 "$pid" 2>/dev/null; then
  kill -KILL "$pid"
  fail "skl doctor was still running 10 s after SIGINT"
fi
set +e
wait "$pid"
RC=$?
set -e
OUT=$(cat "$SANDBOX/int.out") ERR=$(cat "$SANDBOX/int.err")
equals "$RC" "130" "exit code after Ctrl-C"
contains "$OUT" "chat         m1: interrupted"
contains "$OUT" "embeddings   not checked: interrupted"
contains "$ERR" "error: interrupted"
not_contains "$ERR" "not usable" "stderr after Ctrl-C"
equals "$(attempts)" "1" "attempts after Ctrl-C (no retry, no embedding request)"
same_repo

# --- record, then replay offline; a request missing from the cassette names the closest one.
serve record '{"default": {"content": "ok", "dim": 8}}'
cassette="$SANDBOX/doctor.jsonl"
doctor 0 SKL_LLM_PROVIDER=record SKL_LLM_CASSETTE="$cassette" SKL_EMBED_MODEL=e1
equals "$(wc -l <"$cassette" | tr -d ' ')" "2" "cassette lines"
equals "$(attempts)" "2" "attempts while recording"
stop_llm_server
doctor 0 SKL_LLM_PROVIDER=replay SKL_LLM_CASSETTE="$cassette" SKL_EMBED_MODEL=e1
contains "$OUT" "provider     replay (cassette $cassette)"
matches "$OUT" "^chat         m1: ok, [0-9]+ ms, 1 attempt$"
matches "$OUT" "^embeddings   e1: ok, [0-9]+ ms, 1 attempt, dimension 8$"
equals "$(attempts)" "2" "replay touches no network"
# Two chat requests, neither doctor's: line 2 is the closer.
/usr/bin/python3 - "$cassette" "$SANDBOX/other.jsonl" <<'EOF'
import json, sys
chat = next(json.loads(l) for l in open(sys.argv[1]) if json.loads(l)["endpoint"] == "chat/completions")
del chat["fingerprint"]
far = json.loads(json.dumps(chat))
far["request"]["messages"][-1]["content"] = "Summarise the history of Rome in three paragraphs"
near = json.loads(json.dumps(chat))
near["request"]["messages"][-1]["content"] = "Reply with the single word: yes"
with open(sys.argv[2], "w") as f:
    f.write(json.dumps(far) + "\n" + json.dumps(near) + "\n")
EOF
doctor 3 SKL_LLM_PROVIDER=replay SKL_LLM_CASSETTE="$SANDBOX/other.jsonl"
contains "$OUT" "chat         m1: unusable: no answer recorded in $SANDBOX/other.jsonl for this chat/completions request (\"Reply with the single word: ok\"); the closest recorded one, line 2, asks \"Reply with the single word: yes\" and differs in messages[0] (user)"
doctor 3 SKL_LLM_PROVIDER=replay SKL_LLM_CASSETTE="$SANDBOX/missing.jsonl"
contains "$OUT" "the cassette $SANDBOX/missing.jsonl does not exist"

# --- skl search with an embedding model: the same client, its errors on stderr.
printf 'def stack_blocks(scene):\n    """Stack blocks on top of each other."""\n' >"$SANDBOX/stack_blocks.py"
expect_ok skl propose stack_blocks --header "$SANDBOX/stack_blocks.py"
export SKL_EMBED_MODEL=e1
search() { # search RC [ENV=VALUE...]
  local want=$1
  shift
  snapshot_repo
  expect_rc "$want" env "$@" "$SKL" search "stack two blocks"
  same_repo
}
# Every failure of the service is exit 3, as in propose, teach, run and doctor (skl(1) EXIT STATUS).
serve search-key '{"api_key": "sk-right-0000", "default": {"dim": 8}}'
search 3 SKL_LLM_API_KEY=sk-wrong-123456
contains "$ERR" "error: the API key was refused by $SKL_LLM_BASE_URL (401): Incorrect API key provided."
contains "$ERR" "or search with BM25: 'skl search --bm25'"
equals "$(attempts)" "1" "search: attempts on 401"
serve search-invalid-json '{"default": {"fault": "invalid_json"}}'
search 3
contains "$ERR" "error: $SKL_LLM_BASE_URL sent a malformed answer: not JSON"
equals "$(attempts)" "1" "search: attempts on invalid JSON"
serve search-down '{"default": {"fault": "status", "code": 503}}'
search 3
contains "$ERR" "error: $SKL_LLM_BASE_URL answered 503 Service Unavailable 2 times; giving up"
equals "$(attempts)" "2" "search: attempts with 503 every time"
# One 503, then answers: the query and the one skill are embedded, the 503 retried.
serve search-503-once '{"steps": [{"fault": "status", "code": 503}], "default": {"dim": 8}}'
search 0
contains "$OUT" "skills: 1 of 1 on main (embedding: e1)"
contains "$ERR" "embedded 1 record with e1 (stored in the index)"
equals "$(attempts)" "3" "search: the 503, its retry, the skill"
unset SKL_EMBED_MODEL
echo ok
