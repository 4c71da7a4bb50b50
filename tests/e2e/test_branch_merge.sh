# branch, switch, merge: fast-forward, clean merge, per-skill conflicts that change nothing until
# resolved with skl edit + skl merge --continue, and --abort.
source "$(dirname "$0")/lib.sh"
new_repo

write_skill ../a.py alpha "    return 'a1'"
write_skill ../b.py beta "    return 'b1'"
expect_ok skl propose alpha --header ../a.py
expect_ok skl propose beta --header ../b.py

expect_ok skl branch feature
contains "$OUT" "Created branch feature"
expect_rc 2 skl branch feature
contains "$ERR" "a branch named 'feature' already exists"
expect_rc 2 skl branch "bad name"
contains "$ERR" "is not a valid branch name"
expect_ok skl branch --json
contains "$OUT" '"name": "feature"'

# Fast-forward: feature gets one edit, main merges it.
expect_ok skl switch feature
contains "$OUT" "Switched to branch 'feature'"
write_skill ../a2.py alpha "    return 'a2'"
expect_ok skl edit alpha --file ../a2.py -m "alpha on feature"
expect_ok skl switch main
contains "$(cat skills/alpha.py)" "a1" "working tree follows the switch"
expect_ok skl merge feature
contains "$OUT" "Fast-forward"
equals "$(git rev-parse main)" "$(git rev-parse feature)" "fast-forward"
contains "$(cat skills/alpha.py)" "a2"
expect_ok skl merge feature
contains "$OUT" "Already up to date"

# Clean merge: different skills on each side.
expect_ok skl switch feature
write_skill ../a3.py alpha "    return 'a3'"
expect_ok skl edit alpha --file ../a3.py
expect_ok skl switch main
write_skill ../b2.py beta "    return 'b2'"
expect_ok skl edit beta --file ../b2.py
expect_ok skl merge feature -m "bring alpha a3"
contains "$OUT" "Merged as"
equals "$(git rev-list --parents -n 1 HEAD | wc -w)" "3" "merge commit has two parents"
contains "$(git show HEAD:skills/alpha.py)" "a3"
contains "$(git show HEAD:skills/beta.py)" "b2"
contains "$(git log -1 --format=%B | git interpret-trailers --parse)" "Skl-Event: merge"
expect_ok skl log --graph --oneline
contains "$OUT" "|\\" "graph shows the fork"

# Conflict: the same skill changed on both sides.
expect_ok skl switch feature
write_skill ../bf.py beta "    return 'feature beta'"
expect_ok skl edit beta --file ../bf.py
expect_ok skl switch main
write_skill ../bm.py beta "    return 'main beta'"
expect_ok skl edit beta --file ../bm.py
snapshot_repo
expect_rc 1 skl merge feature
contains "$OUT" "conflict: beta (changed on both sides)"
contains "$ERR" "skl merge --continue"
same_repo
contains "$(cat skills/beta.py)" "main beta" "working tree untouched by a stopped merge"
expect_ok skl status
contains "$OUT" "conflict:  beta"
expect_rc 1 skl merge --continue
contains "$ERR" "unresolved conflicts remain: beta"
expect_rc 1 skl edit alpha --file ../a.py
contains "$ERR" "not one of its conflicts"
expect_rc 1 skl switch feature
contains "$ERR" "a merge is in progress"
same_repo

# The editor starts from conflict markers; leaving them is refused.
cat >../keep_markers.sh <<'SH'
#!/bin/sh
grep -q '^<<<<<<< ours' "$1" && grep -q '^>>>>>>> feature' "$1" || exit 7
echo '# looked at it' >>"$1"
SH
chmod +x ../keep_markers.sh
EDITOR=../keep_markers.sh expect_rc 2 skl edit beta
contains "$ERR" "still has conflict markers"
same_repo

write_skill ../br.py beta "    return 'resolved beta'"
expect_ok skl edit beta --file ../br.py
contains "$OUT" "resolved beta"
same_repo
expect_ok skl merge --continue
contains "$OUT" "Merged as"
contains "$(git show HEAD:skills/beta.py)" "resolved beta"
contains "$(cat skills/beta.py)" "resolved beta"
equals "$(git rev-list --parents -n 1 HEAD | wc -w)" "3" "resolved merge has two parents"
[ ! -e .git/skl/merge.json ] || fail "merge state left behind"

# Abort leaves everything as it was.
expect_ok skl switch feature
write_skill ../bf2.py beta "    return 'feature beta 2'"
expect_ok skl edit beta --file ../bf2.py
expect_ok skl switch main
write_skill ../bm2.py beta "    return 'main beta 2'"
expect_ok skl edit beta --file ../bm2.py
snapshot_repo
expect_rc 1 skl merge feature
expect_ok skl merge --abort
same_repo
expect_rc 2 skl merge --abort
contains "$ERR" "no merge in progress"

# Rename on one side, edit on the other: merged by id, no conflict.
expect_ok skl switch -c renamer
expect_ok skl mv alpha alpha_renamed
expect_ok skl switch main
write_skill ../a4.py alpha "    return 'a4'"
expect_ok skl edit alpha --file ../a4.py
expect_ok skl merge renamer
run git show HEAD:skills/alpha_renamed.py
contains "$OUT" "a4" "the edit follows the rename"
not_contains "$(git ls-tree --name-only HEAD skills/)" "skills/alpha.py"

# Deleting branches.
expect_rc 2 skl branch -d main
contains "$ERR" "cannot delete the current branch"
expect_ok skl branch -d renamer
expect_rc 2 skl branch -d renamer
contains "$ERR" "no branch named 'renamer'"
git fsck --full >/dev/null 2>&1 || fail "git fsck"
expect_ok skl fsck
echo ok
