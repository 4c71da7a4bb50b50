# skl import cap-options on a generated memory (tests/support/make_cap_memory.py): skills converted
# to one function, examples as tasks, each skill's history rebuilt (log, diff, bisect naming the
# commit where a signature change broke an old example), every data defect reported and marked
# KNOWN-BAD, hostile pickles refused without running, bad input changing nothing.
source "$(dirname "$0")/lib.sh"
jq_() { /usr/bin/python3 -c "import json,sys; d=json.load(sys.stdin); $1" <<<"$OUT"; }

MEM="$SANDBOX/memory"
MARKER="$SANDBOX/pwned"
/usr/bin/python3 "$SKL_SOURCE_DIR/tests/support/make_cap_memory.py" "$MEM" --malicious --marker "$MARKER" ||
  fail "the memory generator failed"
cd "$SANDBOX"

# Bad input: no memory, not a memory, a non-empty target. Nothing is created.
expect_rc 2 skl import cap-options "$SANDBOX/nowhere" lib
contains "$ERR" "is not a directory"
mkdir empty_dir
expect_rc 2 skl import cap-options empty_dir lib
contains "$ERR" "is not a cap_options memory"
mkdir full && echo x >full/file
expect_rc 2 skl import cap-options "$MEM" full
contains "$ERR" "exists and is not an empty directory"
[ ! -e lib ] || fail "a failed import created lib/"
expect_rc 2 skl import cap-options "$MEM" "$MEM/inside"
contains "$ERR" "is inside the memory folder"
[ ! -e "$MEM/inside" ] || fail "a refused import wrote into the memory"

# A symbolic link in the memory is never followed: a code.py pointing at a file outside it is
# unreadable (its contents go nowhere), a linked skill_library refuses the import.
LINKED="$SANDBOX/linked"
/usr/bin/python3 "$SKL_SOURCE_DIR/tests/support/make_cap_memory.py" "$LINKED" || fail "the generator failed"
printf 'def stack_blocks(top, bottom):\n    """SECRET-TEXT"""\n    return 1\n' >"$SANDBOX/secret.py"
ln -sf "$SANDBOX/secret.py" "$LINKED/skill_library/skills/stack_blocks/code.py"
expect_ok skl import cap-options "$LINKED/" --json   # a trailing slash: the default DIR is linked-skl
[ -d linked-skl ] || fail "the default DIR is not linked-skl"
contains "$(jq_ 'print([x["detail"] for x in d["defects"] if x["where"] == "skill stack_blocks"])')" "it is a symbolic link"
git -C linked-skl log -p --all >"$SANDBOX/linked.log"; ! grep -q SECRET-TEXT "$SANDBOX/linked.log" "$SANDBOX"/linked-skl/skills/* || fail "a linked file's contents were imported"
mv "$LINKED/skill_library" "$SANDBOX/real_library" && ln -s "$SANDBOX/real_library" "$LINKED/skill_library"
expect_rc 2 skl import cap-options "$LINKED" linked2
contains "$ERR" "is a symbolic link: refused"

expect_ok skl import cap-options "$MEM" lib --json
REPORT=$OUT
[ ! -e "$MARKER" ] || fail "a hostile pickle ran code: $MARKER exists"
equals "$(jq_ 'print(sorted(s["name"] for s in d["skills"]))')" \
  "['build_tower', 'col_of', 'inspect_scene', 'make_line', 'place_in_zone', 'put_on_ledge', 'row_of', 'stack_blocks']" "imported skills"
equals "$(jq_ 'print(d["primitives"], d["tasks"], d["known_bad"])')" "['put_first_on_second'] 15 5" "primitives, tasks, known-bad"
equals "$(jq_ 'print({s["name"]: s["versions"] for s in d["skills"]}["stack_blocks"], {s["name"]: s["versions"] for s in d["skills"]}["make_line"])')" \
  "3 2" "versions rebuilt from the examples' skill_code and code.py"
# Every defect kind, with the example it is in.
kinds() { jq_ "print(sorted(set(x['kind'] for x in d['defects'])))"; }
equals "$(kinds)" "['missing-skill', 'no-final', 'stale-initial', 'truncated-final', 'unreadable', 'zone-size']" "defect kinds"
contains "$(jq_ 'print([x["detail"] for x in d["defects"] if x["kind"] == "missing-skill"])')" "calls old_sweep, defined nowhere"
refused=$(jq_ 'print(sum(1 for x in d["defects"] if x["kind"] == "unreadable" and "which a cap_options memory does not hold" in x["detail"]))')
equals "$refused" "4" "the four code-running pickles (os.system, eval, nested, the skill) refused"
contains "$(jq_ 'print([x["detail"] for x in d["defects"] if x["kind"] == "unreadable"])')" "an ndarray of more than"
equals "$(jq_ 'print(sum(1 for x in d["defects"] if "a numpy dtype with fields or a subarray: refused" in x["detail"]))')" "2" \
  "the numpy-state pickles refused"
contains "$(jq_ 'print([x["detail"] for x in d["defects"] if x["kind"] == "unreadable"])')" "truncated"

cd lib
# The conversions: one function per skill file, helpers and imports inside it.
for f in skills/*.py; do
  equals "$(grep -c '^def ' "$f")" "1" "$f holds one top-level function"
done
contains "$(cat skills/build_tower.py)" '    def _above(pose, n):'
not_contains "$(cat skills/place_in_zone.py)" 'from utils'
contains "$(cat skills/place_in_zone.py)" '    import numpy as np'
contains "$(cat skills/build_tower.py)" '"""Stacks blocks into a tower, the first at the bottom."""'
[ ! -e skills/put_first_on_second.py ] || fail "the core primitive became a skill"

# History: log and diff of a skill's versions.
expect_ok skl log stack_blocks --oneline
equals "$(grep -c 'import stack_blocks' <<<"$OUT")" "3" "three commits changed stack_blocks"
expect_ok skl diff stack_blocks@1 stack_blocks@2
contains "$OUT" '+    """Put block top on block bottom, centred."""'
expect_ok git log -1 --format=%B HEAD~1
contains "$OUT" "Skl-Event: import"

# skl test: the old make_line example fails on the new signature; KNOWN-BAD tasks are shown and
# not counted.
expect_rc 1 skl test
contains "$OUT" "9 passed, 1 failed, 5 known-bad (not counted)"
contains "$OUT" "missing 1 required positional argument: 'axis'"
contains "$OUT" "KNOWN-BAD: stale initial scene (not counted)"
contains "$OUT" "KNOWN-BAD: truncated final scene (not counted)"
contains "$OUT" "KNOWN-BAD: no final scene (not counted)"
contains "$OUT" "KNOWN-BAD: calls old_sweep, defined nowhere in the memory (not counted)"
expect_rc 1 skl test --json
equals "$(jq_ 'print(d["summary"]["known_bad"], d["summary"]["failed"])')" "5 1" "JSON counts"
LINE1=$(jq_ 'print([t["task"] for t in d["tasks"] if t["result"] == "ERROR" and not t["known_bad"]][0])')

# bisect names the import commit where make_line gained its parameter.
BREAK=$(git log --format='%H %s' | awk '/import make_line: line the blocks up along y/ { print $1 }')
expect_ok skl bisect "$LINE1"
contains "$OUT" "$BREAK is the first commit where task $LINE1 fails"
contains "$OUT" "event: import"

# The whole import is one operation.
expect_ok skl undo
equals "$(git rev-list --count HEAD)" "1" "undo leaves the first commit only"

# A memory in a git work tree: old_sweep, deleted from the memory, is recovered from its history,
# imported before its caller and deleted again last; the example calling it is no longer KNOWN-BAD,
# passes where the skill exists, and bisect names the deletion.
cd "$SANDBOX"
/usr/bin/python3 "$SKL_SOURCE_DIR/tests/support/make_cap_memory.py" "$SANDBOX/gitmem" --git || fail "the generator failed"
expect_ok skl import cap-options gitmem lib2 --json
contains "$(jq_ 'print(d["recovered"])')" "old_sweep: from git commit $(git -C gitmem rev-parse HEAD~1 | cut -c1-10), deleted in $(git -C gitmem rev-parse HEAD | cut -c1-10)"
equals "$(jq_ 'print(d["known_bad"])')" "4" "the call of old_sweep is no longer a defect"
cd lib2
expect_ok skl log --oneline
contains "$OUT" "import old_sweep: recovered"
equals "$(git log -1 --format=%s)" "import old_sweep: deleted from the memory" "the deletion is the last commit"
[ ! -e skills/old_sweep.py ] || fail "old_sweep is still in the tree"
expect_rc 1 skl test --json
SWEEP=$(jq_ 'print([t["task"] for t in d["tasks"] if t["instruction"] == "sweep the blocks aside"][0])')
equals "$(jq_ 'print([t["result"] for t in d["tasks"] if t["task"] == "'"$SWEEP"'"][0])')" "ERROR" "old_sweep is gone at HEAD"
expect_ok skl bisect "$SWEEP"
contains "$OUT" "$(git rev-parse HEAD) is the first commit where task $SWEEP fails"

# --test: each task with the versions it was recorded with and with the current ones, by cause;
# exit 1 because one example no longer reproduces.
cd "$SANDBOX"
expect_rc 1 skl import cap-options "$MEM" lib3 --test --json
equals "$(jq_ 'import collections; print(sorted(collections.Counter(t["cause"] for t in d["test"]).items()))')" \
  "[('code drift since it was recorded', 1), ('known-bad data', 5), ('reproduces', 9)]" "causes"
equals "$(jq_ 'print([(t["skill"], t["recorded"], t["current"]) for t in d["test"] if t["cause"].startswith("code drift")])')" \
  "[('make_line', 'PASS', 'ERROR')]" "the drifted example"
[ ! -e "$MARKER" ] || fail "a hostile pickle ran code: $MARKER exists"
# The physics the scenes were recorded with: every block and cylinder carries cap_options' 0.1 kg,
# friction 1.0 and 1 kg m^2; the ledge example reproduces with them and not with physical inertia.
equals "$(jq_ 'print([(t["skill"], t["recorded"], t["physical"]) for t in d["test"] if t["physical"] != t["recorded"]])')" \
  "[('put_on_ledge', 'PASS', 'FAIL')]" "the one example whose outcome depends on the recorded inertia"
LEDGE=$(jq_ 'print([t["task"] for t in d["test"] if t["skill"] == "put_on_ledge"][0])')
/usr/bin/python3 - "lib3/tasks/$LEDGE.json" <<'PY' || fail "the imported scene lacks cap_options' physics"
import json, sys
t = json.load(open(sys.argv[1]))
objs = t["scene"]["objects"] + t["final_scene"]["objects"]
assert objs and all(o["mass"] == 0.1 and o["friction"] == 1.0 and o["inertia"] == [1, 1, 1] for o in objs), objs
PY
expect_rc 1 skl import cap-options "$MEM" lib4 --test
contains "$OUT" "physics: 1 of 15 tasks end otherwise with physical inertia"
contains "$OUT" "PASS -> FAIL  put_on_ledge  tk-"
cd lib3
expect_ok skl test --task "$LEDGE"
expect_rc 1 skl test --task "$LEDGE" --physics physical
contains "$ERR" "physics: physical"
expect_rc 1 skl test --task "$LEDGE" --physics physical --json
equals "$(jq_ 'print(d["physics"], d["tasks"][0]["result"])')" "physical FAIL" "physical inertia in the JSON result"
expect_rc 2 skl test --physics pybullet
contains "$ERR" "--physics"
snapshot_repo
expect_rc 2 skl test --physics physical --record
contains "$ERR" "--record keeps the results of the scenes as recorded"
same_repo
cd "$SANDBOX"

# --repair-stale: the stale example's untouched objects start where its recording ends, which its
# provenance says; it is no longer KNOWN-BAD and reproduces. Without the flag nothing is repaired.
expect_rc 1 skl import cap-options "$MEM" lib5 --repair-stale --test --json
equals "$(jq_ 'print(d["known_bad"], len(d["repaired"]))')" "4 1" "one stale scene repaired, four tasks still known-bad"
# The other stale example's code raises: what it would touch is unknown, so it is left as it was.
contains "$(jq_ 'print([x["detail"] for x in d["defects"] if x["kind"] == "stale-initial"])')" \
  "not repaired: its code did not run to its end (exception: list index out of range)"
contains "$(jq_ 'print(d["repaired"][0])')" "objects 8, 6, 7 start where the recording ends"
STALE=$(jq_ 'print([t["task"] for t in d["test"] if t["example"] == "'"$(jq_ 'print(d["repaired"][0].split()[1].rstrip(":"))')"'"][0])')
equals "$(jq_ 'print([(t["recorded"], t["cause"]) for t in d["test"] if t["task"] == "'"$STALE"'"])')" "[('PASS', 'reproduces')]" \
  "the repaired stale example reproduces"
contains "$(cat "lib5/tasks/$STALE.json")" '"repaired": "stale initial scene (--repair-stale): objects 8, 6, 7 start where the recording ends"'
not_contains "$(cat "lib5/tasks/$STALE.json")" "known_bad"
not_contains "$(cat lib3/tasks/*.json)" '"repaired"'

# --branch: into an existing repository on a new branch; HEAD, its branch and the working tree
# stay; a memory skill the repository already has is an error that writes nothing.
cd "$SANDBOX"
new_repo mine
printf 'def place_near(obj, target):\n    """Put obj near target."""\n    pass\n' >"$SANDBOX/pn.py"
expect_ok skl propose place_near --header "$SANDBOX/pn.py"
MAIN=$(git rev-parse main)
expect_ok skl import cap-options "$MEM" --branch cap/import --json
equals "$(jq_ 'print(d["branch"], d["tasks"])')" "cap/import 15" "the branch and its tasks"
equals "$(git rev-parse main)" "$MAIN" "main did not move"
equals "$(git symbolic-ref --short HEAD)" "main" "HEAD stays on main"
[ ! -e skills/stack_blocks.py ] || fail "the working tree followed the import's branch"
equals "$(git rev-list --count main..cap/import)" "$(jq_ 'print(d["commits"])')" "the import's commits are on cap/import only"
equals "$(git log --oneline cap/import -- skills/stack_blocks.py | wc -l)" "3" "stack_blocks's three versions on the branch"
expect_rc 2 skl import cap-options "$MEM" --branch cap/import
contains "$ERR" "a branch named 'cap/import' already exists"
printf 'def stack_blocks(top, bottom):\n    """Mine."""\n    pass\n' >"$SANDBOX/sb.py"
expect_ok skl propose stack_blocks --header "$SANDBOX/sb.py"
snapshot_repo
expect_rc 2 skl import cap-options "$MEM" --branch cap/again
contains "$ERR" "already has skill stack_blocks, which the memory defines too"
same_repo
expect_rc 2 skl import cap-options "$MEM" lib9 --branch x
contains "$ERR" "give no DIR"
