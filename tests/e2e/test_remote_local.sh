# clone, remote, fetch, pull, push against a bare repository on disk (local path and file://).
source "$(dirname "$0")/lib.sh"

skill_of() { git show "$1:skills/$2.py"; }

# Alice starts a library and publishes it to an empty bare repository.
new_repo alice
write_skill ../h.py move_block "    ..."
expect_ok skl propose move_block --header ../h.py -m "needed for stacking"
git init -q --bare "$SANDBOX/server.git"

expect_ok skl remote add origin ../server.git
contains "$OUT" "Added remote 'origin'"
expect_ok skl remote list --json
contains "$OUT" "\"url\": \"$SANDBOX/server.git\"" "relative path stored absolute"
expect_ok skl remote
equals "$OUT" "origin" "remote list"
expect_rc 2 skl remote add origin ../elsewhere.git
contains "$ERR" "error: remote 'origin' already exists"
expect_rc 2 skl remote add 'bad name' ../x.git
contains "$ERR" "is not a valid remote name"

expect_ok skl push -u
contains "$OUT" "[new branch]      main -> main"
contains "$OUT" "Branch 'main' now tracks 'origin/main'"
equals "$(git -C ../server.git rev-parse refs/heads/main)" "$(git rev-parse HEAD)" "server main after push"
equals "$(git rev-parse refs/remotes/origin/main)" "$(git rev-parse HEAD)" "remote-tracking ref after push"
equals "$(git config branch.main.remote)" "origin" "upstream remote"
equals "$(git config branch.main.merge)" "refs/heads/main" "upstream branch"
# The events are plain git commits on the server.
contains "$(git -C ../server.git log --format=%s main)" "propose move_block: needed for stacking" "server git log"
equals "$(git -C ../server.git log -1 --format=%B main | git interpret-trailers --parse | grep Skl-Event)" "Skl-Event: propose"
expect_ok skl op log --json
contains "$OUT" '"description": "push main to origin"' "push in the op log"

expect_ok skl push
contains "$OUT" "Everything up to date"
expect_ok skl push --json
contains "$OUT" '"up_to_date": true'

# Bob clones by path, Carol by file://.
cd "$SANDBOX"
expect_ok skl clone server.git bob
contains "$OUT" "(branch main at $(git -C server.git rev-parse --short=7 main))"
cd bob
equals "$(git rev-parse HEAD)" "$(git -C ../server.git rev-parse main)" "bob's HEAD after clone"
equals "$(git symbolic-ref HEAD)" "refs/heads/main" "bob's branch"
equals "$(cat skills/move_block.py)" "$(cat ../h.py)" "cloned working tree"
[ -z "$(git status --porcelain)" ] || fail "clone left a dirty working tree: $(git status --porcelain)"
equals "$(cat .git/skl/workdir)" "$(git rev-parse 'HEAD^{tree}')" "recorded working tree"
equals "$(git config remote.origin.url)" "$SANDBOX/server.git" "origin of the clone"
expect_ok skl op log --json
equals "$(echo "$OUT" | /usr/bin/python3 -c 'import json,sys; ops=json.load(sys.stdin); print(len(ops), ops[-1]["kind"])')" "1 clone" "op log after clone"
expect_rc 2 skl undo
contains "$ERR" "nothing to undo"
expect_ok skl log --oneline
contains "$OUT" "propose move_block"

cd "$SANDBOX"
expect_ok skl clone "file://$SANDBOX/server.git" carol --json
contains "$OUT" "\"branch\": \"main\""
equals "$(git -C carol rev-parse HEAD)" "$(git -C server.git rev-parse main)" "carol's HEAD after a file:// clone"

# Alice edits and pushes; Bob fetches (his branch stays), then pulls a fast-forward.
cd "$SANDBOX/alice"
write_skill ../v1.py move_block "    return 1"
expect_ok skl edit move_block --file ../v1.py -m "first body"
expect_ok skl push
contains "$OUT" "main -> main"
alice_v1=$(git rev-parse HEAD)
equals "$(git -C ../server.git rev-parse main)" "$alice_v1" "server after alice's second push"

cd "$SANDBOX/bob"
bob_before=$(git rev-parse HEAD)
expect_ok skl fetch
contains "$OUT" "main -> origin/main"
equals "$(git rev-parse refs/remotes/origin/main)" "$alice_v1" "bob's remote-tracking ref after fetch"
equals "$(git rev-parse HEAD)" "$bob_before" "fetch leaves the branch alone"
expect_ok skl fetch
contains "$OUT" "Already up to date"
expect_ok skl op log --json
contains "$OUT" '"kind": "fetch"' "fetch in the op log"

expect_ok skl pull
contains "$OUT" "Fast-forward"
equals "$(git rev-parse HEAD)" "$alice_v1" "bob after pull"
equals "$(cat skills/move_block.py)" "$(cat ../v1.py)" "working tree after pull"
expect_ok skl pull
contains "$OUT" "Already up to date"
# The pull's merge is an operation like any other: undo and redo move the branch.
expect_ok skl undo
equals "$(git rev-parse HEAD)" "$bob_before" "undo of the pull"
equals "$(cat skills/move_block.py)" "$(cat ../h.py)" "working tree after undoing the pull"
expect_ok skl redo
equals "$(git rev-parse HEAD)" "$alice_v1" "redo of the pull"

# Diverged: Bob adds a skill while Alice edits hers. Bob's push is refused until he pulls; the
# pull makes a merge commit with both changes.
write_skill ../g.py grip "    ..."
expect_ok skl propose grip --header ../g.py -m "bob's gripper skill"
cd "$SANDBOX/alice"
write_skill ../v2.py move_block "    return 2"
expect_ok skl edit move_block --file ../v2.py -m "second body"
expect_ok skl push
alice_v2=$(git rev-parse HEAD)

cd "$SANDBOX/bob"
bob_tip=$(git rev-parse HEAD)
expect_rc 1 skl push
contains "$ERR" "error: cannot push 'main' to 'origin'"
contains "$ERR" "hint: run 'skl pull origin' first"
equals "$(git -C ../server.git rev-parse main)" "$alice_v2" "server unchanged by a refused push"
equals "$(git rev-parse refs/remotes/origin/main)" "$alice_v1" "tracking ref unchanged by a refused push"

expect_ok skl pull -m "bring in alice's body"
contains "$OUT" "Merged origin/main as"
equals "$(git rev-parse HEAD^1)" "$bob_tip" "first parent of the merge"
equals "$(git rev-parse HEAD^2)" "$alice_v2" "second parent of the merge"
equals "$(git log -1 --format=%s)" "merge origin/main into main" "merge subject"
equals "$(cat skills/move_block.py)" "$(cat ../v2.py)" "alice's change after the merge"
equals "$(cat skills/grip.py)" "$(cat ../g.py)" "bob's change after the merge"
expect_ok skl push
equals "$(git -C ../server.git rev-parse main)" "$(git rev-parse HEAD)" "server after bob pushes the merge"
contains "$(git -C ../server.git log --format=%s main)" "propose grip: bob's gripper skill" "server git log has bob's event"

# Conflict: both change move_block. The pull fetches, then stops; Bob's branch does not move.
cd "$SANDBOX/alice"
expect_ok skl pull
equals "$(git rev-parse HEAD)" "$(git -C ../server.git rev-parse main)" "alice up to date"
write_skill ../a3.py move_block "    return 'alice'"
expect_ok skl edit move_block --file ../a3.py -m "alice's third"
expect_ok skl push
alice_v3=$(git rev-parse HEAD)
cd "$SANDBOX/bob"
write_skill ../b3.py move_block "    return 'bob'"
expect_ok skl edit move_block --file ../b3.py -m "bob's third"
bob_tip=$(git rev-parse HEAD)
expect_rc 1 skl pull
contains "$OUT" "conflict: move_block (changed on both sides)"
contains "$ERR" "error: pull stopped with conflicts in 1 skill"
contains "$ERR" "skl merge --continue"
equals "$(git rev-parse HEAD)" "$bob_tip" "branch unchanged by a conflicting pull"
equals "$(git rev-parse refs/remotes/origin/main)" "$alice_v3" "the fetch part of the pull happened"
equals "$(cat skills/move_block.py)" "$(cat ../b3.py)" "working tree unchanged by a conflicting pull"
expect_rc 1 skl pull
contains "$ERR" "a merge is in progress"
expect_ok skl merge --abort
expect_rc 1 skl push
contains "$ERR" "run 'skl pull origin' first"

# Errors: unknown remote (2), unreachable (3, with the URL), bad scheme (3).
expect_rc 2 skl push nosuch
contains "$ERR" "error: no remote named 'nosuch'"
contains "$ERR" "hint: "
expect_rc 2 skl fetch nosuch
contains "$ERR" "no remote named 'nosuch'"
expect_ok skl remote add gone "$SANDBOX/does-not-exist.git"
snapshot_repo
expect_rc 3 skl fetch gone
contains "$ERR" "$SANDBOX/does-not-exist.git"
same_repo
expect_rc 3 skl push gone
contains "$ERR" "$SANDBOX/does-not-exist.git"
cd "$SANDBOX"
expect_rc 3 skl clone "bogus://example.invalid/lib.git" bogus
contains "$ERR" "bogus://example.invalid/lib.git"
[ ! -e bogus ] || fail "a failed clone left a directory"

# A plain git repository is not a skill repository: refused, nothing left behind.
git init -q plain
(cd plain && echo hello >README && git add README && git commit -q -m "not skills")
expect_rc 2 skl clone plain plain-copy
contains "$ERR" "not a skl repository (no skl.json at HEAD)"
[ ! -e plain-copy ] || fail "clone of a non-skl repository left plain-copy"
git init -q --bare empty.git
expect_rc 2 skl clone empty.git empty-copy
contains "$ERR" "empty repository"
[ ! -e empty-copy ] || fail "clone of an empty repository left empty-copy"
mkdir full && echo x >full/file
expect_rc 2 skl clone server.git full
contains "$ERR" "already exists and is not an empty directory"
equals "$(cat full/file)" "x" "existing directory untouched"

# Default directory name from the URL.
expect_ok skl clone "file://$SANDBOX/server.git/"
[ -f server/skl.json ] || fail "clone without DIR did not create 'server'"

# Removing a remote removes its remote-tracking branches (one operation).
cd "$SANDBOX/bob"
expect_ok skl remote remove gone
expect_ok skl remote remove origin
contains "$OUT" "Removed remote 'origin'"
[ -z "$(git for-each-ref refs/remotes/origin)" ] || fail "remote-tracking refs left: $(git for-each-ref refs/remotes/origin)"
[ -z "$(git config --get remote.origin.url || true)" ] || fail "remote config left"
expect_ok skl remote list --json
equals "$OUT" "[]" "no remotes left"
expect_rc 2 skl remote remove origin
contains "$ERR" "no remote named 'origin'"
expect_rc 2 skl push
contains "$ERR" "no remote named 'origin'"

# Test results (refs/notes/skl-tests) travel with the branches, only ever as fast-forwards.
# Everything above had none, and none appeared anywhere.
[ -z "$(git -C "$SANDBOX/server.git" for-each-ref refs/notes)" ] || fail "notes on the server without 'skl test --record'"
[ -z "$(git -C "$SANDBOX/carol" for-each-ref refs/notes)" ] || fail "notes in a clone without 'skl test --record'"
notes_of() { git -C "$1" rev-parse -q --verify refs/notes/skl-tests || true; }

cd "$SANDBOX"
new_repo dana
printf 'def place_at(obj, x, y):\n    """Put obj down with its centre at (x, y)."""\n' >"$SANDBOX/pa_h.py"
expect_ok skl propose place_at --header "$SANDBOX/pa_h.py"
printf 'def place_at(obj, x, y):\n    """Put obj down with its centre at (x, y)."""\n    put_first_on_second(get_object_pose(obj), Pose(Point3D(x, y, 0.1)))\n' >"$SANDBOX/pa.py"
expect_ok skl edit place_at --file "$SANDBOX/pa.py" -m "first version"
printf 'objs = get_objects()\nplace_at(objs[0], 0.5, 0.1)\n' >"$SANDBOX/pa_task.py"
expect_ok skl task add place_at --instruction "put the first block at (0.5, 0.1)" --scene "2 red blocks" --code "$SANDBOX/pa_task.py"
expect_ok skl test --record
contains "$OUT" "1 passed, 0 failed"
N1=$(notes_of .)
[ -n "$N1" ] || fail "skl test --record wrote no refs/notes/skl-tests"
git init -q --bare "$SANDBOX/notes.git"
expect_ok skl remote add origin ../notes.git
expect_ok skl push -u
contains "$OUT" " * [new branch]      main -> main"
contains "$OUT" " * [new reference]   refs/notes/skl-tests -> refs/notes/skl-tests"
not_contains "$ERR" "warning:"
equals "$(notes_of ../notes.git)" "$N1" "server's notes after the first push"
equals "$(git rev-parse refs/notes/remotes/origin/skl-tests)" "$N1" "dana's remote-tracking notes after push"
expect_ok skl push --json
contains "$OUT" '"up_to_date": true'
contains "$OUT" '"pushed": false'
expect_ok skl push
contains "$OUT" "Everything up to date"

# A clone brings the results along, in the clone's single operation.
cd "$SANDBOX"
expect_ok skl clone notes.git erin
contains "$OUT" "Test results copied to refs/notes/skl-tests ($(git -C notes.git rev-parse --short=7 refs/notes/skl-tests))"
cd erin
equals "$(notes_of .)" "$N1" "erin's notes after clone"
equals "$(git rev-parse refs/notes/remotes/origin/skl-tests)" "$N1" "erin's remote-tracking notes after clone"
NOTE=$(git notes --ref skl-tests show HEAD)
contains "$NOTE" '"summary"' "the note in the clone"
contains "$NOTE" '"passed": 1' "the note in the clone"
expect_ok skl op log --json
equals "$(echo "$OUT" | /usr/bin/python3 -c 'import json,sys; ops=json.load(sys.stdin); print(len(ops), ops[-1]["kind"])')" "1 clone" "op log after a clone with notes"

# Dana changes the skill and records again; erin's pull fast-forwards branch and notes.
cd "$SANDBOX/dana"
printf 'def place_at(obj, x, y):\n    """Put obj down with its centre at (x, y)."""\n    # tidied\n    put_first_on_second(get_object_pose(obj), Pose(Point3D(x, y, 0.1)))\n' >"$SANDBOX/pa.py"
expect_ok skl edit place_at --file "$SANDBOX/pa.py" -m "tidy"
expect_ok skl test --record
N2=$(notes_of .)
expect_ok skl push
contains "$OUT" "   $(git rev-parse --short=7 "$N1")..$(git rev-parse --short=7 "$N2")  refs/notes/skl-tests -> refs/notes/skl-tests"
equals "$(notes_of ../notes.git)" "$N2" "server's notes after a fast-forward push"
cd "$SANDBOX/erin"
expect_ok skl pull
contains "$OUT" "Fast-forward"
contains "$OUT" "Fast-forward refs/notes/skl-tests to $(git rev-parse --short=7 "$N2") (test results of 'origin')"
not_contains "$ERR" "warning:"
equals "$(notes_of .)" "$N2" "erin's notes after pull"
contains "$(git notes --ref skl-tests show HEAD)" '"summary"' "note on the pulled commit"
# The fetch of the pull moved the notes: undoing it (after the merge) puts them back.
expect_ok skl undo
expect_ok skl undo
equals "$(notes_of .)" "$N1" "erin's notes after undoing the pull's fetch"
equals "$(git rev-parse refs/notes/remotes/origin/skl-tests)" "$N1" "remote-tracking notes after undo"
expect_ok skl redo
expect_ok skl redo
equals "$(notes_of .)" "$N2" "erin's notes after redo"
equals "$(git rev-parse HEAD)" "$(git -C ../dana rev-parse HEAD)" "erin's branch after redo"

# Diverged: dana records again on the same commit and pushes (only the notes move); erin adds a
# skill and records on it. Erin's branch is pushed, her notes are not, and the server's stay.
cd "$SANDBOX/dana"
expect_ok skl test --record
N4=$(notes_of .)
expect_ok skl push
contains "$OUT" "..$(git rev-parse --short=7 "$N4")  refs/notes/skl-tests -> refs/notes/skl-tests"
not_contains "$OUT" "main -> main"
equals "$(notes_of ../notes.git)" "$N4" "server's notes after a notes-only push"
cd "$SANDBOX/erin"
write_skill ../grip.py grip "    ..."
expect_ok skl propose grip --header ../grip.py -m "erin's gripper"
expect_ok skl test --record
N3=$(notes_of .)
expect_ok skl push
contains "$OUT" "main -> main"
not_contains "$OUT" "refs/notes/skl-tests"
contains "$ERR" "warning: the test results were not pushed: refs/notes/skl-tests on 'origin' has results that are not here"
contains "$ERR" "hint: run 'skl fetch origin'"
equals "$(git -C ../notes.git rev-parse main)" "$(git rev-parse HEAD)" "the branch was pushed despite the notes"
equals "$(notes_of ../notes.git)" "$N4" "server's diverged notes not overwritten"
expect_ok skl push --json
contains "$OUT" '"pushed": false'
contains "$OUT" "\"before\": \"$N4\""
equals "$(notes_of ../notes.git)" "$N4" "server's notes after a second push"
# Fetch keeps both: theirs under refs/notes/remotes/origin/, ours where it was, and says how to
# combine them; then push knows they diverged.
expect_ok skl fetch
contains "$OUT" "refs/notes/skl-tests -> refs/notes/remotes/origin/skl-tests"
contains "$ERR" "warning: the test results of 'origin' have diverged from the ones here"
contains "$ERR" "git notes --ref skl-tests merge -s ours refs/notes/remotes/origin/skl-tests"
equals "$(notes_of .)" "$N3" "erin's notes kept by a diverged fetch"
equals "$(git rev-parse refs/notes/remotes/origin/skl-tests)" "$N4" "remote-tracking notes after a diverged fetch"
expect_ok skl push
contains "$OUT" "Everything up to date"
contains "$ERR" "warning: the test results were not pushed: refs/notes/skl-tests on 'origin' has diverged from the one here"
contains "$ERR" "hint: run 'skl fetch origin', combine them with 'git notes --ref skl-tests merge -s ours refs/notes/remotes/origin/skl-tests', then push again"
equals "$(notes_of ../notes.git)" "$N4" "server's notes after a push that knows they diverged"
# The hint works: after the merge the push is a fast-forward, and dana's pull brings both notes.
git notes --ref skl-tests merge -q -s ours refs/notes/remotes/origin/skl-tests
N5=$(notes_of .)
expect_ok skl push
contains "$OUT" "$(git rev-parse --short=7 "$N4")..$(git rev-parse --short=7 "$N5")  refs/notes/skl-tests -> refs/notes/skl-tests"
not_contains "$ERR" "warning:"
equals "$(notes_of ../notes.git)" "$N5" "server's notes after the combined push"
cd "$SANDBOX/dana"
expect_ok skl pull
contains "$OUT" "Fast-forward refs/notes/skl-tests to $(git rev-parse --short=7 "$N5")"
contains "$(git notes --ref skl-tests show HEAD)" '"summary"' "erin's note on her commit, in dana's repository"
contains "$(git notes --ref skl-tests show HEAD~1)" '"summary"' "dana's note, kept"
# In step again: a fetch has nothing to say.
expect_ok skl fetch
contains "$OUT" "Already up to date"
not_contains "$ERR" "warning:"
echo ok
