# skl search: retrieval of accepted tasks and skills on a real repository, with BM25, hints, JSON,
# branches and errors, and with embeddings from a scripted OpenAI-compatible server on 127.0.0.1.
# No command writes tasks yet, so they are committed with plain git, as valid tasks/<id>.json
# records (repo_format/FORMAT.md); the index reads them from history.
source "$(dirname "$0")/lib.sh"
export XDG_CONFIG_HOME="$SANDBOX/xdg"
unset SKL_LLM_MODEL SKL_LLM_BASE_URL SKL_LLM_API_KEY OPENAI_API_KEY SKL_EMBED_MODEL SKL_LLM_PROVIDER SKL_LLM_CASSETTE SKL_LLM_TIMEOUT_SEC
new_repo

propose() { # propose NAME DOCSTRING
  printf 'def %s(scene):\n    """%s"""\n' "$1" "$2" >"../$1.py"
  expect_ok skl propose "$1" --header "../$1.py"
}
propose stack_blocks "Stack blocks on top of each other, largest first."
propose move_block_next_to_reference "Move a block next to a reference block, leaving a gap."
propose open_drawer "Open a drawer by pulling its handle."
propose sort_by_color "Sort the objects on the table into rows by colour."
stack_id=$(skl show stack_blocks --json | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')

task() { # task N INSTRUCTION: writes tasks/tk-<N as 16 hex digits>.json
  local id
  id=$(printf 'tk-%016x' "$1")
  mkdir -p tasks
  cat >"tasks/$id.json" <<EOF
{"checks": [], "code": "pass\n", "created": "2026-01-01T00:00:00Z", "final_scene": null, "format_version": 1,
 "id": "$id", "instruction": "$2", "provenance": {}, "scene": {"format_version": 1, "objects": []}, "seeds": {},
 "skill": "$stack_id"}
EOF
}
task 1 "stack the red blocks on the blue block"
task 2 "put the green cylinder next to the yellow block"
task 3 "open the top drawer of the cabinet"
task 4 "line up the blocks by size"
task 5 "push the cup to the edge of the table"
git add tasks
git commit -q -m "add five accepted tasks"
expect_ok skl fsck

# The obviously relevant task first, with its skill, score and matched words.
snapshot_repo
expect_ok skl search "stack two red blocks"
same_repo
first_task=$(sed -n 2p <<<"$OUT")
contains "$first_task" "tk-0000000000000001  stack the red blocks on the blue block  [stack_blocks]"
contains "$OUT" "tasks: 3 of 5 on main (bm25)"
contains "$OUT" "bm25: matches stack, red, blocks"
not_contains "$OUT" "tk-0000000000000003"
contains "$OUT" "skills: 2 of 4 on main (bm25)"
contains "$OUT" "stack_blocks  Stack blocks on top of each other, largest first."

# Top-K, kinds and JSON.
expect_ok skl search "block" -k 2 --tasks-only --json
/usr/bin/python3 - "$OUT" <<'EOF'
import json, sys
r = json.loads(sys.argv[1])
assert r["backend"] == "bm25" and r["branch"] == "main" and r["k"] == 2, r
assert len(r["tasks"]) == 2 and r["skills"] == [], r
assert r["task_count"] == 5 and r["skill_count"] == 4, r
scores = [t["score"] for t in r["tasks"]]
assert scores == sorted(scores, reverse=True) and scores[0] > 0, scores
t = r["tasks"][0]
assert set(t) == {"kind", "id", "instruction", "skill", "skill_id", "score", "backend", "forced", "reason"}, t
assert t["kind"] == "task" and t["backend"] == "bm25" and t["forced"] is False and t["skill"] == "stack_blocks", t
EOF
expect_ok skl search "open the drawer" --skills-only --json
/usr/bin/python3 - "$OUT" <<'EOF'
import json, sys
r = json.loads(sys.argv[1])
assert r["tasks"] == [] and r["skills"][0]["name"] == "open_drawer", r
assert r["skills"][0]["description"] == "Open a drawer by pulling its handle.", r
EOF

# Hints: a named skill, a misspelt one, the task where …; forced first, with the reason.
expect_ok skl search "push the cup" --hint "use move_block_next_to_reference and stak_blocks, like the task where we stacked the red blocks" --json
/usr/bin/python3 - "$OUT" <<'EOF'
import json, sys
r = json.loads(sys.argv[1])
skills = [(s["name"], s["forced"]) for s in r["skills"]]
assert skills[:2] == [("move_block_next_to_reference", True), ("stack_blocks", True)], skills
assert "1 edit" in r["skills"][1]["reason"], r["skills"][1]
tasks = [(t["id"], t["forced"]) for t in r["tasks"]]
assert tasks[0] == ("tk-0000000000000001", True), tasks
assert tasks[1] == ("tk-0000000000000005", False), tasks
assert "we stacked the red blocks" in r["tasks"][0]["reason"], r["tasks"][0]
assert r["notes"] == [], r
EOF
expect_ok skl search "push the cup" --hint "use frobnicate_widget"
contains "$ERR" "warning: the hint names no skill 'frobnicate_widget' on this branch"

# Editing a task is seen at once; the index follows plain git.
sed -i 's/push the cup/push the mug/' tasks/tk-0000000000000005.json
git commit -q -am "edit a task"
expect_ok skl search "mug" --tasks-only
contains "$OUT" "tk-0000000000000005  push the mug to the edge of the table"
expect_ok skl search "cup" --tasks-only
contains "$OUT" "tasks: no match among 5 on main (bm25)"

# Another branch; a rebuilt index gives the same answer.
expect_ok skl switch -c feature
task 6 "stack the wooden cubes into a tower"
git add tasks
git commit -q -m "a task on feature"
expect_ok skl search "wooden tower" --tasks-only
contains "$OUT" "tk-0000000000000006"
expect_ok skl search "wooden tower" --tasks-only --branch main
contains "$OUT" "no match among 5 on main"
expect_ok skl search "stack the blocks" --hint "use open_drawer" --json
before=$OUT
expect_ok skl index rebuild
expect_ok skl search "stack the blocks" --hint "use open_drawer" --json
equals "$OUT" "$before" "search after index rebuild"
expect_ok skl fsck

# Embeddings: a record's vector is computed once, in any process; the query's every time.
echo '{"default": {"dim": 8}}' >"$SANDBOX/script.json"
start_llm_server "$SANDBOX"
export SKL_LLM_BASE_URL="$LLM_URL" SKL_EMBED_MODEL=test-embed
inputs() { /usr/bin/python3 -c 'import json,sys; print(sum(len(json.loads(l)["body"]["input"]) for l in open(sys.argv[1])))' "$SANDBOX/requests.jsonl"; }
expect_ok skl search "stack two red blocks" --json
contains "$ERR" "embedded 10 records with test-embed (stored in the index)"
/usr/bin/python3 - "$OUT" <<'EOF'
import json, sys
r = json.loads(sys.argv[1])
assert r["backend"] == "embedding" and r["model"] == "test-embed" and r["embedded"] == 10, r
assert len(r["tasks"]) == 6 and len(r["skills"]) == 4, r  # cosine ranks every record
assert all(t["backend"] == "embedding" and "cosine" in t["reason"] for t in r["tasks"]), r
scores = [t["score"] for t in r["tasks"]]
assert scores == sorted(scores, reverse=True) and all(-1 <= x <= 1 for x in scores), scores
EOF
equals "$(inputs)" "11" "inputs embedded: 6 tasks, 4 skills, the query"
expect_ok skl search "stack two red blocks"
contains "$OUT" "tasks: 6 of 6 on feature (embedding: test-embed)"
not_contains "$ERR" "embedded"
equals "$(inputs)" "12" "inputs embedded after a second search: the query only"
expect_ok skl search "stack two red blocks" --bm25
contains "$OUT" "(bm25)"
equals "$(inputs)" "12" "--bm25 asks the server nothing"
# A rebuilt index has lost the vectors: they are computed again, once.
expect_ok skl index rebuild
expect_ok skl search "stack" --tasks-only --json
contains "$OUT" '"embedded": 6'
# The service gone: a clear error, nothing changed; BM25 still works.
stop_llm_server
snapshot_repo
SKL_LLM_TIMEOUT_SEC=5 expect_rc 3 skl search "stack two red blocks"
contains "$ERR" "error: cannot connect to $SKL_LLM_BASE_URL"
contains "$ERR" "search with BM25: 'skl search --bm25'"
same_repo
expect_ok skl search "stack two red blocks" --bm25
unset SKL_LLM_BASE_URL SKL_EMBED_MODEL

# Errors: exit 2, nothing changed.
snapshot_repo
expect_rc 2 skl search ""
contains "$ERR" "error: the instruction is empty"
expect_rc 2 skl search "stack" -k 0
expect_rc 2 skl search "stack" --skills-only --tasks-only
expect_rc 2 skl search "stack" --branch nosuch
contains "$ERR" "error: no branch or commit 'nosuch'"
expect_rc 2 skl search
same_repo
echo ok
