# Shared by tests/e2e/test_*.sh: a sandbox per test and assertions that print what they saw.
# Each test: `source "$(dirname "$0")/lib.sh"`, then plain commands and the helpers below.
set -euo pipefail

: "${SKL:?set SKL to the skl binary (ctest does)}"
SKL_SOURCE_DIR=${SKL_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}

# A private HOME and git identity, so the user's configuration never leaks in or out.
SANDBOX=$(mktemp -d "${TMPDIR:-/tmp}/skl-e2e.XXXXXX")
export HOME="$SANDBOX/home"
mkdir -p "$HOME"
export GIT_AUTHOR_NAME="Test User" GIT_AUTHOR_EMAIL="test@example.com"
export GIT_COMMITTER_NAME="Test User" GIT_COMMITTER_EMAIL="test@example.com"
export GIT_CONFIG_NOSYSTEM=1 NO_COLOR=1
git config --global user.name "Test User"
git config --global user.email "test@example.com"
git config --global init.defaultBranch main
git config --global protocol.file.allow always
unset VISUAL EDITOR

_cleanup_hooks=()
on_exit() { _cleanup_hooks+=("$1"); }
_run_cleanup() {
  local rc=$?
  for h in "${_cleanup_hooks[@]+"${_cleanup_hooks[@]}"}"; do eval "$h" || true; done
  if [ $rc -eq 0 ]; then rm -rf "$SANDBOX"; else echo "sandbox kept: $SANDBOX" >&2; fi
}
trap _run_cleanup EXIT

# The loopback LLM server (tests/support/llm_server.py: the OpenAI protocol, scripted answers,
# injected faults) on DIR/script.json, logging each request to DIR/requests.jsonl.
# start_llm_server DIR stops the one before, sets SERVER (its pid) and LLM_URL (its /v1 base URL);
# stop_llm_server stops it, as the end of the test does.
SERVER=
stop_llm_server() {
  [ -n "$SERVER" ] || return 0
  kill "$SERVER" 2>/dev/null || true
  wait "$SERVER" 2>/dev/null || true
  SERVER=
}
on_exit stop_llm_server
start_llm_server() {
  stop_llm_server
  local dir=$1
  rm -f "$dir/port"
  /usr/bin/python3 "$SKL_SOURCE_DIR/tests/support/llm_server.py" --script "$dir/script.json" --port 0 \
    --port-file "$dir/port" --log "$dir/requests.jsonl" &
  SERVER=$!
  for _ in $(seq 100); do [ -f "$dir/port" ] && break; sleep 0.05; done
  [ -f "$dir/port" ] || fail "llm_server.py did not start ($dir)"
  LLM_URL="http://127.0.0.1:$(cat "$dir/port")/v1"
}

# new_teaching_repo [HEADER]: a fresh repository (new_repo) talking to the running loopback
# server with the scripted model, one attempt per call, and the skill place_next_to proposed
# from HEADER (default: its one-line docstring), as the teaching tests start.
new_teaching_repo() {
  new_repo
  expect_ok skl config llm.base_url "$LLM_URL"
  expect_ok skl config llm.model scripted-1
  expect_ok skl config llm.max_attempts 1
  local header=${1:-$SANDBOX/place_next_to.header.py}
  if [ -z "${1:-}" ]; then
    printf 'def place_next_to(obj, ref, gap=0.01):\n    """Put obj on the right of ref (larger y), leaving `gap` metres between them."""\n' >"$header"
  fi
  expect_ok skl propose place_next_to --header "$header" -m "placing blocks side by side"
}
cd "$SANDBOX"

skl() { "$SKL" "$@"; }

fail() {
  echo "FAIL: $*" >&2
  exit 1
}

# run CMD...: runs it, keeping stdout in $OUT, stderr in $ERR and the exit code in $RC.
run() {
  set +e
  "$@" >"$SANDBOX/.out" 2>"$SANDBOX/.err"
  RC=$?
  set -e
  OUT=$(cat "$SANDBOX/.out")
  ERR=$(cat "$SANDBOX/.err")
}

# expect_rc N CMD...: runs CMD and fails unless it exits with N.
expect_rc() {
  local want=$1
  shift
  run "$@"
  if [ "$RC" -ne "$want" ]; then
    echo "--- stdout:" >&2; echo "$OUT" >&2; echo "--- stderr:" >&2; echo "$ERR" >&2
    fail "'$*' exited $RC, expected $want"
  fi
}
expect_ok() { expect_rc 0 "$@"; }

contains() { # contains HAYSTACK NEEDLE [what]
  case "$1" in
    *"$2"*) ;;
    *) echo "--- text was:" >&2; echo "$1" >&2; fail "${3:-text} does not contain '$2'" ;;
  esac
}
not_contains() {
  case "$1" in
    *"$2"*) echo "--- text was:" >&2; echo "$1" >&2; fail "${3:-text} contains '$2'" ;;
    *) ;;
  esac
}
equals() { # equals ACTUAL EXPECTED [what]
  [ "$1" = "$2" ] || fail "${3:-value}: expected '$2', got '$1'"
}

# A fresh skl repository in $SANDBOX/$1 (default repo); cds into it.
new_repo() {
  local d=${1:-repo}
  "$SKL" init "$d" >/dev/null
  cd "$SANDBOX/$d"
}

# write_skill FILE NAME [BODY]: a skill source with a docstring.
write_skill() {
  local file=$1 name=$2 body=${3:-"    pass"}
  printf 'def %s(obj, target):\n    """Move obj next to target."""\n%s\n' "$name" "$body" >"$file"
}

# Refs and objects unchanged: snapshot_repo before, same_repo after.
snapshot_repo() { (cd "${1:-.}" && git for-each-ref --format='%(refname) %(objectname)' | sort; git -C "${1:-.}" symbolic-ref -q HEAD || true) >"$SANDBOX/.snap"; }
same_repo() {
  local now
  now=$( (cd "${1:-.}" && git for-each-ref --format='%(refname) %(objectname)' | sort; git -C "${1:-.}" symbolic-ref -q HEAD || true) )
  [ "$now" = "$(cat "$SANDBOX/.snap")" ] || { diff <(echo "$now") "$SANDBOX/.snap" >&2 || true; fail "refs changed"; }
}

free_port() { /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
