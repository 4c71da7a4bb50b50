#!/usr/bin/env bash
# Re-records skl demo's cassette (scripts/demo/cassette.jsonl) after a prompt or retrieval change:
# serves the scripted answers of scripts/demo/script.py on loopback, runs `skl demo --record`, and
# labels every line as scripted. Usage: scripts/record-demo.sh [build/cli/skl]
set -euo pipefail
cd "$(dirname "$0")/.."
skl=$(realpath "${1:-build/cli/skl}")
work=$(mktemp -d /tmp/skl-record-demo.XXXXXX)
trap 'kill $server 2>/dev/null || true; rm -rf "$work"' EXIT
/usr/bin/python3 scripts/demo/script.py "$work/script.json"
/usr/bin/python3 tests/support/llm_server.py --script "$work/script.json" --port 0 --port-file "$work/port" &
server=$!
for _ in $(seq 100); do [ -f "$work/port" ] && break; sleep 0.05; done
SKL_LLM_BASE_URL="http://127.0.0.1:$(cat "$work/port")/v1" SKL_LLM_PROVIDER=openai SKL_LLM_API_KEY= \
  "$skl" demo "$work/repo" --record "$work/cassette.jsonl" >"$work/out.txt"
/usr/bin/python3 - "$work/cassette.jsonl" scripts/demo/cassette.jsonl <<'PY'
import json, sys
with open(sys.argv[2], "w") as out:
    for line in open(sys.argv[1]):
        j = json.loads(line)
        j["note"] = "scripted: written by the skl developers (scripts/demo/script.py), not a model's answer"
        out.write(json.dumps(j, sort_keys=True, ensure_ascii=False) + "\n")
PY
echo "recorded $(wc -l <scripts/demo/cassette.jsonl) exchanges into scripts/demo/cassette.jsonl"
