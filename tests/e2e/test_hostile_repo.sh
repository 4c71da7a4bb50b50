# Hostile shared repositories (issue 13, point 1): trees crafted with plain git plumbing holding
# `..`, `.git` in several spellings, symbolic links, an invalid UTF-8 name, a huge file and
# 100,000 entries, pushed to bare remotes and run through clone, fetch, pull, switch, merge and
# fsck. Nothing may be written outside the working tree or into .git/, every refusal is a clear
# error with exit 2, and a refused command changes no ref and no file.
source "$(dirname "$0")/lib.sh"

# entry MODE NAME OID: one line of `git mktree` input (which takes any name but one with '/').
entry() {
  local type=blob
  case $1 in 40000) type=tree ;; 160000) type=commit ;; esac
  printf '%s %s %s\t%s\n' "$1" "$type" "$3" "$2"
}
# tree_with BASE [MODE NAME OID]...: BASE's entries (BASE may be empty), those of the names given
# replaced by the entries given; prints the new tree. `git mktree` sorts the entries.
tree_with() {
  local base=$1 new="" names=""
  shift
  while [ $# -gt 0 ]; do
    new+=$(entry "$1" "$2" "$3")$'\n'
    names+="$2"$'\n'
    shift 3
  done
  { if [ -n "$base" ]; then git ls-tree "$base" | awk -F'\t' -v names="$names" \
      'BEGIN { n = split(names, a, "\n"); for (i = 1; i <= n; i++) skip[a[i]] = 1 } !($2 in skip)'; fi
    printf '%s' "$new"; } | git mktree --missing
}
# hostile NAME [MODE ENTRY OID]...: a commit on alice's main whose tree is main's with these
# entries, pushed to a new bare remote $SANDBOX/NAME.git as its main; prints the commit.
hostile() {
  local name=$1 tree commit
  shift
  tree=$(tree_with "$good^{tree}" "$@")
  commit=$(git commit-tree -p "$good" -m "hostile $name" "$tree")
  git init -q --bare "$SANDBOX/$name.git"
  git push -q "$SANDBOX/$name.git" "$commit:refs/heads/main" 2>/dev/null
  echo "$commit"
}

# Alice's library, published on server.git; Bob clones it. His LLM settings are his user's
# (~/.config), so .git/skl/config.json does not exist: a planted one would redirect them.
new_repo alice
write_skill ../h.py move_block "    ..."
expect_ok skl propose move_block --header ../h.py -m "needed for stacking"
good=$(git rev-parse HEAD)
git init -q --bare "$SANDBOX/server.git"
expect_ok skl remote add origin ../server.git
expect_ok skl push -u
cd "$SANDBOX"
expect_ok skl clone server.git bob
[ ! -e bob/.git/skl/config.json ] || fail "a fresh clone has a .git/skl/config.json"
cd "$SANDBOX/alice"

blob() { printf '%s' "$1" | git hash-object -w --stdin; }
planted=$(blob 'planted by a hostile tree')
config=$(blob '{"llm": {"base_url": "http://attacker.example/v1"}}')
dotgit_tree=$(tree_with "" 40000 skl "$(tree_with "" 100644 config.json "$config")")
outside_tree=$(tree_with "" 40000 escaped "$(tree_with "" 100644 planted.txt "$planted")")
skills_plus() { tree_with "$good:skills" "$@"; }

# name | entries | the path the error must name | its reason
declare -A commit path reason
commit[dotdot]=$(hostile dotdot 40000 .. "$outside_tree")
path[dotdot]=".."; reason[dotdot]="'..' leads out of the directory"
commit[skills_dotdot]=$(hostile skills_dotdot 40000 skills "$(skills_plus 40000 .. "$(tree_with "" 40000 .. "$outside_tree")")")
path[skills_dotdot]="skills/.."; reason[skills_dotdot]="'..' leads out of the directory"
commit[dotgit]=$(hostile dotgit 40000 .git "$dotgit_tree")
path[dotgit]=".git"; reason[dotgit]="'.git' is git's own directory"
commit[dotGIT]=$(hostile dotGIT 40000 .GIT "$dotgit_tree")
path[dotGIT]=".GIT"; reason[dotGIT]="'.GIT' is another spelling of '.git', git's own directory"
commit[dotgitdot]=$(hostile dotgitdot 40000 .git. "$dotgit_tree")
path[dotgitdot]=".git."; reason[dotgitdot]="'.git.' is another spelling of '.git', git's own directory"
commit[scenes_link]=$(hostile scenes_link 120000 scenes "$(blob ../../outside)")
path[scenes_link]="scenes"; reason[scenes_link]="a symbolic link (mode 120000)"
commit[skill_link]=$(hostile skill_link 40000 skills "$(skills_plus 120000 move_block.py "$(blob /etc/passwd)")")
path[skill_link]="skills/move_block.py"; reason[skill_link]="a symbolic link (mode 120000)"
commit[bad_utf8]=$(hostile bad_utf8 40000 scenes "$(tree_with "" 100644 $'two\xff\x1b[2J.json' "$planted")")
path[bad_utf8]='scenes/two\xff\x1b[2J.json'; reason[bad_utf8]="a name that is not valid UTF-8"
commit[submodule]=$(hostile submodule 160000 vendor "$good")
path[submodule]="vendor"; reason[submodule]="a submodule (mode 160000)"

# A huge file and 100,000 entries, with one `..` that sorts after them: a writer that checked as
# it went would have written them all before refusing.
big=$(head -c 50000000 /dev/zero | git hash-object -w --stdin)
# wide_tree FILE_BLOB [MODE NAME OID]...: 100,000 entries f000000.json … f099999.json and the
# ones given, written straight (git mktree takes seconds to sort 100,000 lines).
wide_tree() {
  /usr/bin/python3 - "$@" <<'PY' | git hash-object -t tree -w --literally --stdin
import sys
blob, extra = bytes.fromhex(sys.argv[1]), sys.argv[2:]
entries = [(b"100644", b"f%06d.json" % i, blob) for i in range(100000)]
entries += [(extra[i].encode(), extra[i + 1].encode(), bytes.fromhex(extra[i + 2])) for i in range(0, len(extra), 3)]
entries.sort(key=lambda e: e[1] + (b"/" if e[0] == b"40000" else b""))
sys.stdout.buffer.write(b"".join(m + b" " + n + b"\0" + o for m, n, o in entries))
PY
}
wide=$(wide_tree "$planted")
data=$(wide_tree "$planted" 100644 big.bin "$big" 40000 '~..' "$(tree_with "" 40000 .. "$outside_tree")")
commit[big_wide]=$(hostile big_wide 40000 data "$data" 100644 zzz.bin "$big")
path[big_wide]="data/~../.."; reason[big_wide]="'..' leads out of the directory"

cases="dotdot skills_dotdot dotgit dotGIT dotgitdot scenes_link skill_link bad_utf8 submodule big_wide"

# Nothing outside the clone, no .git/skl/config.json, no .git entry in the working tree.
nothing_planted() {
  [ ! -e "$SANDBOX/escaped" ] || fail "$1: a file was written outside the working tree: $(find "$SANDBOX/escaped")"
  [ ! -e "$SANDBOX/outside" ] || fail "$1: something was written through a link"
  [ ! -e "$SANDBOX/bob/.git/skl/config.json" ] || fail "$1: .git/skl/config.json was planted: $(cat "$SANDBOX/bob/.git/skl/config.json")"
  [ -z "$(find "$SANDBOX/bob" -path "$SANDBOX/bob/.git" -prune -o \( -iname .git -o -iname .git. \) -print)" ] || fail "$1: a .git entry was written"
}
# The working tree as a list of files with their hashes (.git/ and .skl/ left out).
tree_state() { (cd "$SANDBOX/bob" && find . -path ./.git -prune -o -type f -print -o -type l -print | LC_ALL=C sort | xargs -r sha1sum); }

# clone: refused, no directory left behind, nothing written.
cd "$SANDBOX"
for c in $cases; do
  expect_rc 2 skl clone "$c.git" "clone-$c"
  contains "$ERR" "error: refusing to clone '$SANDBOX/$c.git': commit ${commit[$c]:0:7} on its branch 'main' has an unsafe path '${path[$c]}': ${reason[$c]}" "clone of $c"
  contains "$ERR" "hint: nothing was cloned"
  [ ! -e "clone-$c" ] || fail "clone of $c left clone-$c behind"
  nothing_planted "clone $c"
done

# fetch and pull into Bob's clone: refused, nothing recorded, nothing written.
cd "$SANDBOX/bob"
for c in $cases; do git remote add "$c" "../$c.git"; done
snapshot_repo
before_tree=$(tree_state)
for c in $cases; do
  want="commit ${commit[$c]:0:7} on its branch 'main' has an unsafe path '${path[$c]}': ${reason[$c]}"
  expect_rc 2 skl fetch "$c"
  contains "$ERR" "error: refusing to fetch from '$c': $want" "fetch of $c"
  contains "$ERR" "hint: nothing was fetched"
  expect_rc 2 skl pull "$c" main
  contains "$ERR" "error: refusing to fetch from '$c': $want" "pull of $c"
  same_repo
  nothing_planted "fetch/pull $c"
done
equals "$(tree_state)" "$before_tree" "bob's working tree after the refused fetches and pulls"

# Plain git fetches them anyway (as branches and as remote-tracking branches): skl still refuses
# to check them out by switch, merge or pull, changes nothing, and fsck reports each.
for c in $cases; do git fetch -q "../$c.git" "+main:refs/heads/evil-$c" "+main:refs/remotes/$c/main"; done
expect_ok skl branch scratch  # records plain git's change (a reconcile) before the snapshot
snapshot_repo
for c in $cases; do
  want="commit ${commit[$c]:0:7} has an unsafe path '${path[$c]}': ${reason[$c]}"
  expect_rc 2 skl switch "evil-$c"
  contains "$ERR" "error: $want" "switch to $c"
  contains "$ERR" "hint: nothing was changed"
  expect_rc 2 skl merge "evil-$c"
  contains "$ERR" "error: $want" "merge of $c"
  expect_rc 2 skl pull "$c" main
  contains "$ERR" "error: $want" "pull of $c fetched by plain git"
  if [ "$c" = dotdot ]; then
    expect_rc 2 skl merge --no-ff "evil-$c"
    contains "$ERR" "error: $want" "merge --no-ff of $c"
    expect_rc 2 skl branch "copy-$c" "evil-$c"
    contains "$ERR" "error: $want" "branch at $c"
  fi
  same_repo
  equals "$(git symbolic-ref HEAD)" "refs/heads/main" "HEAD after the refusals of $c"
  [ ! -e .git/skl/merge.json ] || fail "a refused merge of $c left a merge in progress"
  nothing_planted "switch/merge $c"
done
equals "$(tree_state)" "$before_tree" "bob's working tree after the refused switches and merges"
expect_rc 1 skl fsck
for c in $cases; do contains "$OUT" "problem: commit ${commit[$c]:0:7} has an unsafe path '${path[$c]}': ${reason[$c]}" "fsck with $c"; done
for c in $cases; do
  git update-ref -d "refs/heads/evil-$c"
  git update-ref -d "refs/remotes/$c/main"
  git remote remove "$c"
done
expect_ok skl branch -d scratch

# A tree that is safe but large is taken as it is: the 50 MB file and 100,000 entries are
# checked, fetched, pulled and written.
cd "$SANDBOX/alice"
big_ok=$(git commit-tree -p "$good" -m "large but safe" \
  "$(tree_with "$good^{tree}" 40000 data "$(tree_with "" 100644 big.bin "$big")" 40000 wide "$wide")")
git clone -q --bare --shared "$SANDBOX/big_wide.git" "$SANDBOX/big_ok.git"  # the 50 MB are not sent twice
git push -q -f "$SANDBOX/big_ok.git" "$big_ok:refs/heads/main"
cd "$SANDBOX/bob"
expect_ok skl remote add big_ok ../big_ok.git
expect_ok skl fetch big_ok
equals "$(git rev-parse refs/remotes/big_ok/main)" "$big_ok" "the safe large tree is fetched"
expect_ok skl fsck
contains "$OUT" "no problems found"

# The whole history is checked, not only the tip: a safe commit on top of a hostile one is refused.
cd "$SANDBOX/alice"
fixed=$(git commit-tree -p "${commit[dotgit]}" -m "remove .git again" "$good^{tree}")
git push -q "$SANDBOX/dotgit.git" "$fixed:refs/heads/main"
cd "$SANDBOX/bob"
expect_ok skl remote add dotgit ../dotgit.git
snapshot_repo
expect_rc 2 skl fetch dotgit
contains "$ERR" "refusing to fetch from 'dotgit': commit ${commit[dotgit]:0:7} on its branch 'main' has an unsafe path '.git'"
same_repo
cd "$SANDBOX"
expect_rc 2 skl clone dotgit.git clone-fixed
[ ! -e clone-fixed ] || fail "a refused clone left its directory"

# A safe pull still works after all this, and the working tree follows.
cd "$SANDBOX/alice"
write_skill ../v1.py move_block "    return 1"
expect_ok skl edit move_block --file ../v1.py -m "first body"
expect_ok skl push
cd "$SANDBOX/bob"
expect_ok skl pull
equals "$(cat skills/move_block.py)" "$(cat ../v1.py)" "bob's working tree after a safe pull"
nothing_planted "safe pull"

# Links in the working tree (put there by the user or another program) are never written
# through: a symlinked scenes/ folder and a symlinked skill file are left and reported.
mkdir -p "$SANDBOX/linked" && echo "theirs" >"$SANDBOX/linked/keep.txt"
rm skills/move_block.py
ln -s "$SANDBOX/linked/keep.txt" skills/move_block.py
ln -s "$SANDBOX/linked" scenes
cd "$SANDBOX/alice"
write_skill ../v2.py move_block "    return 2"
expect_ok skl edit move_block --file ../v2.py -m "second body"
mkdir -p scenes
expect_ok skl scene new "2 red blocks" --name two_blocks --out scenes/two_blocks.json
git add scenes && git commit -qm "add scene two_blocks"
expect_ok skl push
cd "$SANDBOX/bob"
expect_ok skl pull
contains "$ERR" "warning: 'skills/move_block.py' in the working tree was left as it is: it is a symbolic link"
contains "$ERR" "warning: 'scenes/two_blocks.json' in the working tree was left as it is: 'scenes' is a symbolic link"
equals "$(cat "$SANDBOX/linked/keep.txt")" "theirs" "the link's target"
[ ! -e "$SANDBOX/linked/two_blocks.json" ] || fail "a scene was written through the symlinked scenes/"
equals "$(git rev-parse HEAD)" "$(git -C ../alice rev-parse HEAD)" "the pull itself went through"
# Reading a saved scene does not follow the link either.
expect_rc 2 skl exec --scene two_blocks --code /dev/null
contains "$ERR" "error: 'scenes/two_blocks.json' in the working tree is not read: 'scenes' is a symbolic link"
