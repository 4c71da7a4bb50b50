# A rollout dies with the skl that started it, in both runtime modes (issue 13, point 4): code
# that tries to clear its parent-death signal and start a session of its own, then sleeps far past
# its limit, is gone moments after `kill -9` of skl, as is everything skl started for it.
source "$(dirname "$0")/lib.sh"

new_repo
expect_ok skl scene new "1 blue block" --seed 1 --out "$SANDBOX/table.json"
cat >"$SANDBOX/escape.py" <<'PY'
imp = np.load.__globals__['__builtins__']['__import__']
os, ctypes, time = imp('os'), imp('ctypes'), imp('time')
libc = ctypes.CDLL(None)
libc.prctl(1, 0, 0, 0, 0)  # PR_SET_PDEATHSIG 0
try:
    os.setsid()
except OSError:
    pass
time.sleep(300)
PY

# Every process below PID, transitively.
descendants() {
  local todo=("$1") out=() p c
  while [ ${#todo[@]} -gt 0 ]; do
    p=${todo[0]}
    todo=("${todo[@]:1}")
    for c in $(cat /proc/[0-9]*/stat 2>/dev/null | awk -v p="$p" '$4 == p { print $1 }'); do
      out+=("$c")
      todo+=("$c")
    done
  done
  echo "${out[@]+"${out[@]}"}"
}
alive() { local n=0; for p in $1; do [ -e "/proc/$p" ] && [ "$(awk '{print $3}' "/proc/$p/stat" 2>/dev/null)" != Z ] && n=$((n + 1)); done; echo $n; }

# The persistent runtime of this test alone (its socket lives under XDG_RUNTIME_DIR), so its
# processes are this test's.
export XDG_RUNTIME_DIR="$SANDBOX/xdg"
mkdir -m 700 "$XDG_RUNTIME_DIR"
daemon_pid() { pgrep -f "skl-runtime --serve $XDG_RUNTIME_DIR" | head -1 || true; }
on_exit 'd=$(daemon_pid); [ -n "$d" ] && kill "$d"'

for mode in 0 1; do
  export SKL_RUNTIME_DAEMON=$mode
  "$SKL" exec --scene "$SANDBOX/table.json" --code "$SANDBOX/escape.py" >/dev/null 2>&1 &
  SKLPID=$!
  # Wait until the code runs: the runtime, its rollout's two processes and a spare are there.
  procs=
  for _ in $(seq 150); do
    sleep 0.1
    if [ "$mode" = 0 ]; then root=$SKLPID; else root=$(daemon_pid); fi
    [ -n "$root" ] && procs=$(descendants "$root")
    [ "$(wc -w <<<"$procs")" -ge 4 ] && break
  done
  [ "$(wc -w <<<"$procs")" -ge 3 ] || fail "mode $mode: the rollout did not start ($procs)"
  sleep 1
  kill -9 "$SKLPID"
  wait "$SKLPID" 2>/dev/null || true
  left=
  for _ in $(seq 50); do
    sleep 0.1
    left=$(alive "$procs")
    [ "$left" = 0 ] && break
  done
  [ "$left" = 0 ] || { ps -o pid,ppid,pgid,sid,stat,cmd -p "$(tr ' ' ',' <<<"$procs")" >&2 || true; fail "mode $mode: $left processes outlived kill -9 of skl"; }
done
echo ok
