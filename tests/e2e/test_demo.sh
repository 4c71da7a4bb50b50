# skl demo: the bundled scripted session replays offline in a fresh repository, with corrections,
# a hint, a step back and an accept refused until the regression is fixed; the library it leaves
# is valid and its tasks pass.
source "$(dirname "$0")/lib.sh"
unset SKL_LLM_MODEL SKL_LLM_BASE_URL SKL_LLM_API_KEY OPENAI_API_KEY SKL_EMBED_MODEL SKL_LLM_PROVIDER SKL_LLM_CASSETTE
export SKL_LLM_BASE_URL=http://127.0.0.1:9/v1  # nothing listens there: the demo must not need it

expect_ok skl demo "$SANDBOX/demo"
contains "$OUT" "scripted answers written by the skl developers"
contains "$OUT" '$ skl correct "leave only a 1 cm gap"'
contains "$OUT" '$ skl hint "use get_object_size for both widths"'
contains "$OUT" '$ skl back 1'
# The wrong version (no half widths) drops each block partly onto its neighbour: both earlier
# tasks fail (with simulated contact the neighbour is pushed too).
contains "$OUT" "accept refused: 2 earlier tasks fail with this version"
contains "$OUT" "def place_next_to(obj, ref, gap=0.01):"
contains "$OUT" "rollout.gif"
contains "$OUT" "put the green block right of the red block\": green_block_1: "
cd "$SANDBOX/demo"
equals "$(git log --format=%s --grep='^Skl-Event: accept' | wc -l | tr -d ' ')" "3" "three accepted tasks"
equals "$(git log --merges --oneline | wc -l | tr -d ' ')" "3" "three sessions merged"
equals "$(git status --porcelain)" "" "pictures and the cassette are not changes"
expect_ok skl fsck
expect_ok skl test
contains "$OUT" "3 passed, 0 failed"
GIF=$(find .skl/sessions -name rollout.gif | head -1)
[ -s "$GIF" ] || fail "no animation written"
# Every exchange of the bundled cassette says it is scripted.
equals "$(/usr/bin/python3 -c 'import json,sys; print(all("scripted" in json.loads(l)["note"] for l in open(sys.argv[1])))' "$SKL_SOURCE_DIR/scripts/demo/cassette.jsonl")" "True"
expect_rc 2 skl demo "$SANDBOX/demo"
contains "$ERR" "is not empty"
