#!/usr/bin/env bash
# Re-records the cassette of skl eval's offline test (tests/eval/tabletop-1/cassette.jsonl) after a
# change to the actor prompt or to suites/tabletop-1: serves the scripted model of
# tests/support/eval_llm_script.py on loopback (each case answered by the plan written there with
# tests/eval/tabletop-1/reference/ and wrong/), runs `skl eval tabletop-1 --no-library --record`,
# labels every line as scripted, and writes the result that plan must give to expected.json.
# Usage: scripts/record-eval-cassette.sh [build/cli/skl]
set -euo pipefail
cd "$(dirname "$0")/.."
skl=$(realpath "${1:-build/cli/skl}")
out=tests/eval/tabletop-1
work=$(mktemp -d /tmp/skl-record-eval.XXXXXX)
trap 'kill $server 2>/dev/null || true; rm -rf "$work"' EXIT
/usr/bin/python3 tests/support/eval_llm_script.py suites/tabletop-1 "$out" "$work/script.json" "$out/expected.json"
/usr/bin/python3 tests/support/llm_server.py --script "$work/script.json" --port 0 --port-file "$work/port" &
server=$!
for _ in $(seq 100); do [ -f "$work/port" ] && break; sleep 0.05; done
(cd "$work" && SKL_LLM_BASE_URL="http://127.0.0.1:$(cat "$work/port")/v1" SKL_LLM_PROVIDER=openai SKL_LLM_API_KEY= \
  "$skl" eval tabletop-1 --no-library --model scripted-eval-1 --record "$work/cassette.jsonl" >"$work/out.txt")
/usr/bin/python3 - "$work/cassette.jsonl" "$out/cassette.jsonl" <<'PY'
import json, sys
with open(sys.argv[2], "w") as out:
    for line in open(sys.argv[1]):
        j = json.loads(line)
        j["note"] = "scripted: tests/support/eval_llm_script.py answers with hand-written solutions, not a model"
        out.write(json.dumps(j, sort_keys=True, ensure_ascii=False) + "\n")
PY
cat "$work/out.txt"
echo "recorded $(wc -l <"$out/cassette.jsonl") exchanges into $out/cassette.jsonl"
