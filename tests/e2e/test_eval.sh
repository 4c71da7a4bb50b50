# skl eval (issue 16): the shipped suite's cases proved by hand-written solutions (each reference
# passes on every seed, each wrong solution fails on every seed); the offline replay of a cassette
# recorded against the scripted model gives exactly the rates that model's plan says; against the
# live scripted server: exact rates, replay equal to record, the library and its ablation, the
# report, --compare, Ctrl-C and a vanished service keeping what finished, bad suites refused.
source "$(dirname "$0")/lib.sh"
jq_() { /usr/bin/python3 -c "import json,sys; d=json.load(sys.stdin); $1" <<<"$OUT"; }
EVAL="$SKL_SOURCE_DIR/tests/eval/tabletop-1"

# ---- the shipped suite: its checks tell the reference solutions from the wrong ones -------------
expect_ok skl eval tabletop-1 --no-library --solutions "$EVAL/reference" --json
equals "$(jq_ 'print([c["id"] for c in d["cases"] if c["passed"] != c["attempts"]])')" "[]" "reference solutions that fail"
equals "$(jq_ 'print(d["summary"]["passed"] == d["summary"]["attempts"] >= 69, len(d["cases"]) >= 23)')" "True True" "every seed"
expect_ok skl eval tabletop-1 --no-library --solutions "$EVAL/wrong" --json
equals "$(jq_ 'print([c["id"] for c in d["cases"] if c["passed"] > 0])')" "[]" "wrong solutions that pass"
equals "$(jq_ 'print(d["summary"]["outcomes"])')" "{'check-failed': $(jq_ 'print(d["summary"]["attempts"])')}" \
  "every wrong solution runs and fails its checks"
# More wrong solutions (wrong-2/: a lopsided pyramid, six blocks on a ring instead of two rows of
# three), and doing nothing at all: no check holds by itself.
expect_ok skl eval tabletop-1 --no-library --solutions "$EVAL/wrong-2" --case pyramid-6 --case palletise-2x3 --json
equals "$(jq_ 'print([(c["id"], c["passed"], c["attempts"]) for c in d["cases"]])')" \
  "[('palletise-2x3', 0, 3), ('pyramid-6', 0, 3)]" "the wrong-2 solutions"
equals "$(jq_ 'print(sorted({k["expr"][:5] for c in d["cases"] if c["id"] == "palletise-2x3" for a in c["results"] for k in a["checks"] if not k["ok"]}))')" \
  "['grid(']" "the ring fails the grid only"
mkdir -p nothing && for f in "$EVAL"/reference/*.py; do echo 'say("nothing")' >"nothing/$(basename "$f")"; done
expect_ok skl eval tabletop-1 --no-library --solutions nothing --seeds 1 --json
equals "$(jq_ 'print([c["id"] for c in d["cases"] if c["passed"] > 0])')" "[]" "cases that pass when nothing is done"

# ---- offline: the recorded cassette gives exactly what the scripted model's plan says ----------
# (whatever model is configured: a replay asks with the cassette's)
SKL_LLM_MODEL=another-model expect_ok skl eval tabletop-1 --replay "$EVAL/cassette.jsonl" --json
/usr/bin/python3 - "$EVAL/expected.json" "$SANDBOX/.out" <<'PY' || fail "the replayed rates differ from the plan"
import json, sys
got, want = json.load(open(sys.argv[2])), json.load(open(sys.argv[1]))
cases = {c["id"]: {"passed": c["passed"], "attempts": c["attempts"], "outcomes": c["outcomes"]} for c in got["cases"]}
assert cases == want["cases"], [(k, cases.get(k), v) for k, v in want["cases"].items() if cases.get(k) != v]
assert got["summary"]["passed"] == want["passed"] and got["model"] == "scripted-eval-1" and got["library"] is None
assert got["suite"]["name"] == "tabletop-1" and len(got["suite"]["sha256"]) == 64 and len(got["actor_prompt_sha256"]) == 64
PY

# ---- bad suites: clear errors, nothing runs ------------------------------------------------------
expect_rc 2 skl eval "$SANDBOX/nowhere" --solutions "$EVAL/reference"
contains "$ERR" "no suite folder or built-in suite named"
mkdir -p bad && printf '{"format_version": 1, "id": "x", "kind": "k", "instruction": "i", "scene": "1 red block",\n "seeds": [1], "checks": ["on(\x27red_block_1\x27, \x27blue_block_1\x27)"]}' >bad/x.json
expect_rc 2 skl eval bad --solutions "$EVAL/reference"
contains "$ERR" "bad/x.json: \$.checks[0]:"
contains "$ERR" "blue_block_1"
expect_rc 2 skl eval tabletop-1 --case no-such-case --solutions "$EVAL/reference"
contains "$ERR" "suite tabletop-1 has no case 'no-such-case'"
expect_rc 2 skl eval tabletop-1 --record a.jsonl --replay b.jsonl
# A solution that is not text is that attempt's failure, not the run's.
mkdir -p sols && printf 'say("\xe9")\n' >sols/zone-red-block.py && cp "$EVAL/reference/tower-2.py" sols/
expect_ok skl eval tabletop-1 --case zone-red-block --case tower-2 --seeds 1 --solutions sols --json
equals "$(jq_ 'print({c["id"]: c["outcomes"] for c in d["cases"]})')" "{'tower-2': {'pass': 1}, 'zone-red-block': {'no-code': 1}}" \
  "a bad solution fails alone"
expect_rc 2 skl eval --compare only-one.json

# ---- live, against the scripted server -----------------------------------------------------------
# A small suite: two cases the scripted model solves, one it fails, one whose code loops forever.
mkdir -p mini
for id in zone-red-block tower-2 left-of-block; do cp "$SKL_SOURCE_DIR/suites/tabletop-1/$id.json" mini/; done
/usr/bin/python3 - mini <<'PY'
import json, sys
c = json.load(open(sys.argv[1] + "/zone-red-block.json"))
c.update(id="loop-forever", instruction="spin until the end of time", seeds=[1])
json.dump(c, open(sys.argv[1] + "/loop-forever.json", "w"))
PY
fence() { /usr/bin/python3 -c 'import json,sys; print(json.dumps("```python\n" + open(sys.argv[1]).read() + "\n```\n"))' "$1"; }
mkdir -p llm
INSTR() { /usr/bin/python3 -c 'import json,sys; print(json.dumps("Task: " + json.load(open(sys.argv[1]))["instruction"]))' "mini/$1.json"; }
cat >llm/script.json <<JSON
{"steps": [
  {"match": $(INSTR zone-red-block), "content": $(fence "$EVAL/reference/zone-red-block.py"), "repeat": 3},
  {"match": $(INSTR tower-2), "content": $(fence "$EVAL/reference/tower-2.py"), "repeat": 2},
  {"match": $(INSTR tower-2), "content": $(fence "$EVAL/wrong/tower-2.py")},
  {"match": $(INSTR left-of-block), "content": $(fence "$EVAL/wrong/left-of-block.py"), "repeat": 3},
  {"match": "Task: spin until the end of time", "content": "\`\`\`python\nwhile True:\n    pass\n\`\`\`\n"}
]}
JSON
start_llm_server "$SANDBOX/llm"
export SKL_LLM_BASE_URL="$LLM_URL" SKL_LLM_MODEL=scripted-2 SKL_LLM_API_KEY= SKL_LLM_MAX_ATTEMPTS=1
expect_ok skl eval mini --no-library --record rec.jsonl --time-limit 3 --json --html report.html
RECORDED=$OUT
rates() { jq_ 'print({c["id"]: (c["passed"], c["attempts"]) for c in d["cases"]})'; }
equals "$(rates)" "{'left-of-block': (0, 3), 'loop-forever': (0, 1), 'tower-2': (2, 3), 'zone-red-block': (3, 3)}" "exact rates"
equals "$(jq_ 'print(d["summary"]["passed"], d["summary"]["attempts"], d["summary"]["outcomes"])')" \
  "5 10 {'check-failed': 4, 'limit': 1, 'pass': 5}" "outcomes by kind"
equals "$(jq_ 'print(d["summary"]["llm_calls"], d["summary"]["prompt_tokens"] > 0, d["summary"]["cost_usd"])')" "10 True None" "LLM figures"
equals "$(jq_ 'print(round(d["summary"]["ci95"][0], 3), round(d["summary"]["ci95"][1], 3))')" "0.237 0.763" "the Wilson interval of 5 of 10"
# The report: one page, nothing fetched, a chart, the failing attempts with pictures and code.
page=$(cat report.html)
contains "$page" "<svg"
contains "$page" "data:image/png;base64,"
contains "$page" "while True:"
not_contains "$page" 'src="http'
not_contains "$page" "<script"
# Replay: offline (the server stopped), the same numbers and the same code.
stop_llm_server
expect_ok skl eval mini --no-library --replay rec.jsonl --time-limit 3 --json
equals "$(rates)" "{'left-of-block': (0, 3), 'loop-forever': (0, 1), 'tower-2': (2, 3), 'zone-red-block': (3, 3)}" "replayed rates"
echo "$RECORDED" >recorded.json
/usr/bin/python3 - recorded.json "$SANDBOX/.out" <<'PY' || fail "the replay differs from the recording"
import json, sys
a, b = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
strip = lambda d: [(c["id"], [(r["seed"], r["outcome"], r["code"], r["prompt_sha256"]) for r in c["results"]]) for c in d["cases"]]
assert strip(a) == strip(b)
assert a["model"] == b["model"] == "scripted-2" and a["suite"] == b["suite"]
PY

# --compare: which cases changed between two results.
cp "$SANDBOX/.out" replayed.json
/usr/bin/python3 - <<'PY'
import json
d = json.load(open("replayed.json"))
for c in d["cases"]:
    if c["id"] == "left-of-block":
        c["results"][0]["outcome"] = "pass"
json.dump(d, open("better.json", "w"))
PY
expect_ok skl eval --compare recorded.json better.json --html compare.html
contains "$OUT" "left-of-block"
contains "$OUT" "0/3 -> 1/3  +33 points"
contains "$OUT" "total: 50% -> 60% (+10 points); 1 cases better, 0 worse"
not_contains "$OUT" "tower-2"
[ -s compare.html ] || fail "no comparison page"
# Three results: each case under each, and a page with a bar per result.
expect_ok skl eval --compare recorded.json better.json replayed.json --html three.html
contains "$(tr -s ' ' <<<"$OUT")" "left-of-block 0/3 1/3 0/3"
contains "$(tr -s ' ' <<<"$OUT")" "total 50% 60% 50%"
equals "$(grep -c '<rect' three.html)" "12" "a bar per case and result"
expect_rc 2 skl eval --compare recorded.json report.html
contains "$ERR" "report.html"

# The library and its ablation: with --library the prompt offers the repository's skill, without
# it not; the result names the library's commit.
cat >llm/script.json <<JSON
{"steps": [{"match": $(INSTR zone-red-block), "content": $(fence "$EVAL/reference/zone-red-block.py"), "repeat": 10}]}
JSON
start_llm_server "$SANDBOX/llm"
export SKL_LLM_BASE_URL="$LLM_URL"
new_repo lib
printf 'def put_red_in_zone(zone):\n    """Put the red block in the zone."""\n    pass\n' >"$SANDBOX/h.py"
expect_ok skl propose put_red_in_zone --header "$SANDBOX/h.py"
: >"$SANDBOX/llm/requests.jsonl"
expect_ok skl eval "$SANDBOX/mini" --case zone-red-block --seeds 1 --json
equals "$(jq_ 'print(d["library"]["commit"])')" "$(git rev-parse HEAD)" "the library's commit"
contains "$(cat "$SANDBOX/llm/requests.jsonl")" "def put_red_in_zone"
: >"$SANDBOX/llm/requests.jsonl"
expect_ok skl eval "$SANDBOX/mini" --case zone-red-block --seeds 1 --no-library --json
equals "$(jq_ 'print(d["library"])')" "None" "no library"
not_contains "$(cat "$SANDBOX/llm/requests.jsonl")" "def put_red_in_zone"
# --library REV: any revision, resolved once; its skills, not the branch's now.
git tag lib-v1
printf 'def put_blue_in_zone(zone):\n    """Put the blue block in the zone."""\n    pass\n' >"$SANDBOX/h2.py"
expect_ok skl propose put_blue_in_zone --header "$SANDBOX/h2.py"
for rev in lib-v1 HEAD~1 "$(git rev-parse --short HEAD~1)"; do
  : >"$SANDBOX/llm/requests.jsonl"
  expect_ok skl eval "$SANDBOX/mini" --case zone-red-block --seeds 1 --library "$rev" --json
  equals "$(jq_ 'print(d["library"]["commit"], d["library"]["rev"])')" "$(git rev-parse lib-v1) $rev" "the revision's commit"
  contains "$(cat "$SANDBOX/llm/requests.jsonl")" "def put_red_in_zone"
  not_contains "$(cat "$SANDBOX/llm/requests.jsonl")" "put_blue_in_zone"
done
: >"$SANDBOX/llm/requests.jsonl"
expect_ok skl eval "$SANDBOX/mini" --case zone-red-block --seeds 1 --library main --json
equals "$(jq_ 'print(d["library"]["commit"], d["library"]["rev"])')" "$(git rev-parse HEAD) main" "the branch's tip"
contains "$(cat "$SANDBOX/llm/requests.jsonl")" "put_blue_in_zone"
expect_rc 2 skl eval "$SANDBOX/mini" --library no-such-branch --seeds 1
contains "$ERR" "no branch or commit 'no-such-branch'"
cd "$SANDBOX"

# Ctrl-C: the attempts that finished are printed, exit 130.
cat >llm/script.json <<JSON
{"steps": [
  {"match": $(INSTR zone-red-block), "content": $(fence "$EVAL/reference/zone-red-block.py")},
  {"match": $(INSTR zone-red-block), "fault": "delay", "seconds": 60, "content": "late"}
]}
JSON
start_llm_server "$SANDBOX/llm"
export SKL_LLM_BASE_URL="$LLM_URL"
"$SKL" eval mini --no-library --case zone-red-block --json >int.json 2>int.err &
pid=$!
for _ in $(seq 200); do [ "$(grep -c chat/completions llm/requests.jsonl 2>/dev/null)" = 2 ] && break; sleep 0.1; done
sleep 0.5
kill -INT "$pid"
set +e; wait "$pid"; rc=$?; set -e
equals "$rc" "130" "exit status after Ctrl-C"
OUT=$(cat int.json)
equals "$(jq_ 'print(d["interrupted"], d["summary"]["attempts"], d["summary"]["passed"])')" "True 1 1" "the finished attempt kept"

# The service gone part-way: exit 3, what finished is printed.
cat >llm/script.json <<JSON
{"steps": [
  {"match": $(INSTR zone-red-block), "content": $(fence "$EVAL/reference/zone-red-block.py")},
  {"match": $(INSTR zone-red-block), "fault": "status", "code": 500, "message": "down"}
]}
JSON
start_llm_server "$SANDBOX/llm"
export SKL_LLM_BASE_URL="$LLM_URL"
expect_rc 3 skl eval mini --no-library --case zone-red-block
contains "$OUT" "zone-red-block"
contains "$OUT" "1/1"
contains "$ERR" "the LLM failed, so the evaluation stopped"
