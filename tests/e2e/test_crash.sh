# Crash safety (issue 2, SPEC §4: "kill -9 at any instant leaves a valid repository and an index
# that rebuilds"). Each round starts a writing command in the background, SIGKILLs it after a
# random delay drawn from a seeded generator (between 0 and the command's measured duration, so
# kills land before, inside and after the write), checks what the kill left, then runs a second
# command of the mix that must succeed (a stale *.lock must not block it). At the end: git fsck,
# every acknowledged event in `skl log`, skl fsck, and a rebuilt index equal to the incremental one.
# Kills during `skl index rebuild` follow.
#
# SKL_CRASH_SEED and SKL_CRASH_ROUNDS reproduce or extend a run; the seed is printed.
source "$(dirname "$0")/lib.sh"

SEED=${SKL_CRASH_SEED:-20261213}
ROUNDS=${SKL_CRASH_ROUNDS:-50}
RANDOM=$SEED
echo "seed $SEED, $ROUNDS rounds"

new_repo

# A slow $EDITOR: the kill can land while skl waits for it. It writes the text named by
# $EDIT_SRC into the file skl gives it.
cat >"$SANDBOX/slow_editor.sh" <<'EOF'
#!/bin/sh
sleep 0.05
cat "$EDIT_SRC" >"$1"
EOF
chmod +x "$SANDBOX/slow_editor.sh"

# ---- helpers ------------------------------------------------------------------------------------

now_ms() { local t=${EPOCHREALTIME/./}; echo $((t / 1000)); }
skills_at_head() { git ls-tree --name-only HEAD skills/ | sed -n 's#^skills/\(.*\)\.py$#\1#p'; }
branches() { git for-each-ref --format='%(refname:short)' refs/heads; }
current_branch() { git symbolic-ref --short HEAD; }
reachable() { git rev-list --branches | sort; }
pick() { local a=("$@"); echo "${a[RANDOM % ${#a[@]}]}"; }
sleep_ms() { sleep "$(($1 / 1000)).$(printf '%03d' $(($1 % 1000)))"; }
# Commit ids `skl log` shows for a branch (full ids, sorted).
log_ids() {
  "$SKL" log --branch "$1" --json | /usr/bin/python3 -c 'import json,sys; print("\n".join(sorted(r["commit"] for r in json.load(sys.stdin))))'
}

N=0  # a counter for unique names and contents
# next_command [no_undo]: fills CMD (an array), KIND and, for edits, EDIT_NAME / EDIT_FILE.
next_command() {
  local r=$((RANDOM % 100)) skills
  N=$((N + 1))
  mapfile -t skills < <(skills_at_head)
  local nbranch
  nbranch=$(branches | wc -l)
  if [ ${#skills[@]} -eq 0 ]; then r=40; fi          # nothing to edit or rename: propose
  if [ "$r" -ge 80 ] && [ "$nbranch" -lt 2 ]; then r=75; fi  # nothing to switch to: branch
  if [ "$r" -ge 90 ] && [ "${1:-}" = no_undo ]; then r=0; fi
  EDIT_NAME="" EDIT_FILE=""
  if [ "$r" -lt 30 ]; then
    KIND=edit
    EDIT_NAME=$(pick "${skills[@]}")
    EDIT_FILE="$SANDBOX/src_$N.py"
    write_skill "$EDIT_FILE" "$EDIT_NAME" "    return $N"
    CMD=(edit "$EDIT_NAME" --file "$EDIT_FILE" -m "round $N")
  elif [ "$r" -lt 40 ] && [ ${#skills[@]} -gt 0 ]; then
    KIND=edit_editor
    EDIT_NAME=$(pick "${skills[@]}")
    EDIT_FILE="$SANDBOX/src_$N.py"
    write_skill "$EDIT_FILE" "$EDIT_NAME" "    return 'editor $N'"
    CMD=(edit "$EDIT_NAME" -m "round $N")
  elif [ "$r" -lt 55 ]; then
    KIND=propose
    EDIT_NAME="p$N"
    EDIT_FILE="$SANDBOX/src_$N.py"
    write_skill "$EDIT_FILE" "$EDIT_NAME"
    CMD=(propose "$EDIT_NAME" --header "$EDIT_FILE")
  elif [ "$r" -lt 70 ]; then
    KIND=mv
    CMD=(mv "$(pick "${skills[@]}")" "m$N")
  elif [ "$r" -lt 80 ]; then
    KIND=branch
    CMD=(branch "b$N")
  elif [ "$r" -lt 90 ]; then
    KIND=switch
    local cur others
    cur=$(current_branch)
    mapfile -t others < <(branches | grep -vx "$cur")
    CMD=(switch "$(pick "${others[@]}")")
  else
    KIND=undo
    CMD=(undo)
  fi
}

# run_cmd: runs CMD to the end; sets RC, OUT, ERR.
run_cmd() { EDITOR="$SANDBOX/slow_editor.sh" EDIT_SRC="$EDIT_FILE" run "$SKL" "${CMD[@]}"; }

declare -A ACKED=()    # commit id → what acknowledged it
declare -A UNDONE=()   # acknowledged commits a later undo removed from every branch
declare -A DUR=()      # kind → measured duration in ms
LOAD_PCT=100           # how long commands take now, relative to DUR
KILLED=0 KILLED_APPLIED=0 STALE_LOCKS=0

# check_outcome WAS_KILLED: what the command left, given the state before it (B_* variables).
check_outcome() {
  local killed=$1 after_reach removed tip parent
  after_reach=$(reachable)
  removed=$(comm -23 <(echo "$B_REACH") <(echo "$after_reach"))
  if [ -n "$removed" ]; then
    # Only an undo takes commits away.
    [ "$KIND" = undo ] || fail "'skl ${CMD[*]}' (killed=$killed) lost commits: $removed"
    for c in $removed; do
      if [ -n "${ACKED[$c]:-}" ]; then UNDONE[$c]=1; fi
    done
  fi
  local acked=0
  if [ "$RC" -eq 0 ]; then
    acked=1
    case $KIND in
      edit | edit_editor | propose | mv)
        [[ $OUT =~ ^\[([0-9a-f]{7})\]\  ]] || fail "'skl ${CMD[*]}' exited 0 without its [commit] line: $OUT"
        tip=$(git rev-parse "$(current_branch)")
        [ "${tip:0:7}" = "${BASH_REMATCH[1]}" ] || fail "acknowledged ${BASH_REMATCH[1]} is not the branch tip $tip"
        parent=$(git rev-parse "$tip^")
        equals "$parent" "$B_TIP" "parent of the acknowledged commit"
        ACKED[$tip]="$N ${CMD[*]}"
        if [ "${KIND#edit}" != "$KIND" ]; then
          equals "$(git show "$tip:skills/$EDIT_NAME.py")" "$(cat "$EDIT_FILE")" "source committed by 'skl ${CMD[*]}'"
        fi
        ;;
      branch) git rev-parse -q --verify "refs/heads/${CMD[1]}" >/dev/null || fail "acknowledged branch ${CMD[1]} is missing" ;;
      switch) equals "$(current_branch)" "${CMD[1]}" "HEAD after an acknowledged switch" ;;
      undo) contains "$OUT" "Undid operation" ;;
    esac
  elif [ "$killed" = 0 ]; then
    echo "--- stdout:" >&2; echo "$OUT" >&2; echo "--- stderr:" >&2; echo "$ERR" >&2
    fail "'skl ${CMD[*]}' (not killed) exited $RC"
  fi
  # Atomic: a killed edit, propose or mv either did nothing to the branch or made one whole commit
  # on top of the old tip.
  if [ $acked = 0 ] && [ "$B_HEAD" = "$(git symbolic-ref -q HEAD)" ]; then
    case $KIND in
      edit | edit_editor | propose | mv)
        tip=$(git rev-parse HEAD)
        if [ "$tip" != "$B_TIP" ]; then
          KILLED_APPLIED=$((KILLED_APPLIED + 1))
          equals "$(git rev-parse "$tip^")" "$B_TIP" "parent of a commit a killed command made"
          if [ "${KIND#edit}" != "$KIND" ]; then
            equals "$(git show "$tip:skills/$EDIT_NAME.py")" "$(cat "$EDIT_FILE")" "source committed by a killed edit"
          fi
        fi
        ;;
    esac
  fi
}

snapshot_before() {
  B_REACH=$(reachable)
  B_HEAD=$(git symbolic-ref -q HEAD)
  B_TIP=$(git rev-parse HEAD)
}

# ---- set-up and measurement ---------------------------------------------------------------------

for s in alpha beta gamma; do
  write_skill "../$s.py" "$s"
  expect_ok skl propose "$s" --header "../$s.py"
done

# ---- what a kill leaves, made on purpose -----------------------------------------------------------

# An empty, PID-less lock file, as libgit2 leaves when killed while it holds a ref (LIBGIT2-NOTES:
# 2-7 of 30 kills), fresh (a live plain-git writer could own a lock that young, so skl waits for it
# to age, then takes over) or old. Each write that needs the lock must still work.
stale_lock_write() { # stale_lock_write LOCKFILE AGE CMD...
  local lock=.git/$1 age=$2
  shift 2
  : >"$lock"
  if [ "$age" = old ]; then touch -d '-1 hour' "$lock"; fi
  expect_ok skl "$@"
  [ ! -e "$lock" ] || fail "'skl $*' left the stale $lock"
}
for age in fresh old; do
  write_skill "../lock_$age.py" alpha "    return 'lock $age'"
  stale_lock_write "refs/heads/$(current_branch).lock" $age edit alpha --file "../lock_$age.py"
  equals "$(git show HEAD:skills/alpha.py)" "$(cat "../lock_$age.py")" "edit past a stale branch lock"
  write_skill "../ops_$age.py" alpha "    return 'ops $age'"
  stale_lock_write refs/skl/ops.lock $age edit alpha --file "../ops_$age.py"
  equals "$(git show refs/skl/ops:op.json | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["kind"])')" \
    "edit" "last op record after a stale ops lock"
  expect_ok skl branch "lock_$age"
  stale_lock_write HEAD.lock $age switch "lock_$age"
  equals "$(current_branch)" "lock_$age" "HEAD after a switch past a stale HEAD.lock"
  stale_lock_write HEAD.lock $age switch main
  git pack-refs --all  # deleting a packed branch rewrites packed-refs, under packed-refs.lock
  stale_lock_write packed-refs.lock $age branch -D "lock_$age"
  git rev-parse -q --verify "refs/heads/lock_$age" >/dev/null && fail "branch lock_$age not deleted"
  write_skill "../index_$age.py" alpha "    return 'index $age'"
  stale_lock_write index.lock $age edit alpha --file "../index_$age.py"
  equals "$(git status --porcelain --untracked-files=all)" "" "git status after a write past a stale index.lock"
done

# Killed between moving the branch and recording the operation: the next write records what
# happened ("reconcile"), and `skl undo` takes back that change at the first try. A plain-git
# commit leaves the repository in the same state.
before_tip=$(git rev-parse HEAD)
write_skill skills/alpha.py alpha "    return 'by plain git'"
git commit -q -am "alpha changed with plain git"
expect_ok skl undo
contains "$OUT" "Undid operation"
contains "$OUT" "refs changed outside skl"
equals "$(git rev-parse HEAD)" "$before_tip" "HEAD after undoing the change skl did not record"
equals "$(git status --porcelain --untracked-files=all)" "" "git status after the undo"

# Typical duration of each kind, measured here (machine and load vary): the slowest of 3 runs.
for kind in edit edit_editor propose mv branch switch undo; do
  best=0
  for i in 1 2 3; do
    # Draw until the mix gives this kind (keeps the arguments valid for the current state).
    until next_command && [ "$KIND" = "$kind" ]; do :; done
    snapshot_before
    t0=$(now_ms)
    run_cmd
    t1=$(now_ms)
    check_outcome 0
    if [ $((t1 - t0)) -gt "$best" ]; then best=$((t1 - t0)); fi
  done
  DUR[$kind]=$best
done
run "$SKL" index rebuild
t0=$(now_ms); expect_ok skl index rebuild; DUR[rebuild]=$(($(now_ms) - t0))
echo "durations (ms): $(for k in "${!DUR[@]}"; do printf '%s=%s ' "$k" "${DUR[$k]}"; done)"

# ---- the kills ----------------------------------------------------------------------------------

for round in $(seq 1 "$ROUNDS"); do
  next_command
  snapshot_before
  delay=$((RANDOM % (DUR[$KIND] * LOAD_PCT / 100 + 1)))
  EDITOR="$SANDBOX/slow_editor.sh" EDIT_SRC="$EDIT_FILE" "$SKL" "${CMD[@]}" >"$SANDBOX/.out" 2>"$SANDBOX/.err" &
  pid=$!
  sleep_ms "$delay"
  kill -KILL "$pid" 2>/dev/null || true
  set +e
  wait "$pid" 2>/dev/null
  RC=$?
  set -e
  OUT=$(cat "$SANDBOX/.out")
  ERR=$(cat "$SANDBOX/.err")
  killed=0
  if [ "$RC" -eq 137 ]; then killed=1; KILLED=$((KILLED + 1)); fi
  echo "round $round: skl ${CMD[*]} killed after ${delay} ms: rc=$RC"
  STALE_LOCKS=$((STALE_LOCKS + $(find .git -name '*.lock' | wc -l)))
  check_outcome "$killed"

  # The next command must work, whatever the kill left (stale ref locks, a half-written index,
  # an op log one step behind the refs, a working tree not yet updated).
  next_command
  snapshot_before
  t0=$(now_ms)
  run_cmd
  # The load on the machine changes while the test runs: follow it (every round, whatever the
  # kind), so kills keep landing inside the commands.
  LOAD_PCT=$(((LOAD_PCT + 100 * ($(now_ms) - t0) / (DUR[$KIND] + 1)) / 2))
  check_outcome 0
done
echo "$KILLED of $ROUNDS commands killed ($KILLED_APPLIED after their commit was made), $STALE_LOCKS stale lock files seen, load at the end $LOAD_PCT%"
[ "$KILLED" -ge $((ROUNDS / 4)) ] || fail "only $KILLED of $ROUNDS kills landed before the command ended: the test tests nothing"

# ---- the end state ------------------------------------------------------------------------------

# One more write brings the working tree and the git index along after the last kill.
next_command no_undo
snapshot_before
run_cmd
check_outcome 0

expect_ok git fsck --full --strict
for b in $(branches); do
  equals "$(log_ids "$b")" "$(git rev-list "refs/heads/$b" | sort)" "skl log --branch $b"
done
all_logged=$(for b in $(branches); do log_ids "$b"; done | sort -u)
acked_count=0
for c in "${!ACKED[@]}"; do
  if [ -n "${UNDONE[$c]:-}" ]; then continue; fi
  acked_count=$((acked_count + 1))
  grep -qx "$c" <<<"$all_logged" || fail "acknowledged event $c (${ACKED[$c]}) is not in skl log"
done
echo "$acked_count acknowledged events in skl log (${#UNDONE[@]} more were undone by skl undo)"
[ "$acked_count" -ge $((ROUNDS / 2)) ] || fail "only $acked_count acknowledged events: too few to check"

# The working tree follows HEAD: no half-written or temporary files left behind.
equals "$(git status --porcelain --untracked-files=all)" "" "git status after the last write"

# The incremental index equals one rebuilt from history.
expect_ok skl index dump
incremental=$OUT
expect_ok skl index rebuild
expect_ok skl index dump
if [ "$OUT" != "$incremental" ]; then
  diff <(echo "$incremental") <(echo "$OUT") >&2 || true
  fail "the incrementally maintained index differs from a rebuilt one"
fi

expect_ok skl fsck
contains "$OUT" "no problems found"
not_contains "$OUT" "did not match history"

# Kills during `skl index rebuild`: the index must come back whole.
for round in $(seq 1 10); do
  delay=$((RANDOM % (DUR[rebuild] + 1)))
  "$SKL" index rebuild >/dev/null 2>&1 &
  pid=$!
  sleep_ms "$delay"
  kill -KILL "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  expect_ok skl log --oneline
  equals "$(log_ids "$(current_branch)")" "$(git rev-list HEAD | sort)" "skl log after a killed index rebuild (round $round)"
done

expect_ok skl index dump
incremental=$OUT
expect_ok skl index rebuild
expect_ok skl index dump
equals "$OUT" "$incremental" "index after the killed rebuilds"
echo ok
