# clone, push, fetch, pull over git:// against `git daemon` on loopback, and a push the server's
# pre-receive hook rejects (libgit2 skips hooks over file://, so this needs a real server).
source "$(dirname "$0")/lib.sh"

# wait_for_port PORT PID: polls until the server accepts connections (fails if it died).
wait_for_port() {
  local port=$1 pid=$2 i
  for i in $(seq 1 200); do
    if (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null; then return 0; fi
    kill -0 "$pid" 2>/dev/null || { cat "$SANDBOX/server.log" >&2 || true; fail "the server exited before listening on $port"; }
    sleep 0.05
  done
  fail "nothing listens on 127.0.0.1:$port after 10 s"
}

mkdir -p "$SANDBOX/srv"
git init -q --bare "$SANDBOX/srv/lib.git"
port=$(free_port)
git daemon --reuseaddr --base-path="$SANDBOX/srv" --export-all --enable=receive-pack \
  --listen=127.0.0.1 --port="$port" "$SANDBOX/srv" >"$SANDBOX/server.log" 2>&1 &
pid=$!
on_exit "kill $pid"
wait_for_port "$port" "$pid"
url="git://127.0.0.1:$port/lib.git"
server="$SANDBOX/srv/lib.git"

# Alice publishes.
new_repo alice
write_skill ../h.py move_block "    ..."
expect_ok skl propose move_block --header ../h.py -m "needed for stacking"
expect_ok skl remote add origin "$url"
expect_ok skl push --set-upstream origin main
contains "$OUT" "To $url"
equals "$(git -C "$server" rev-parse main)" "$(git rev-parse HEAD)" "server main after push over git://"
contains "$(git -C "$server" log --format=%s main)" "propose move_block: needed for stacking" "server git log"

# Bob clones.
cd "$SANDBOX"
expect_ok skl clone "$url" bob
equals "$(git -C bob rev-parse HEAD)" "$(git -C "$server" rev-parse main)" "bob after clone over git://"
equals "$(cat bob/skills/move_block.py)" "$(cat h.py)" "cloned file"

# Alice edits and pushes; Bob fetches and pulls.
cd "$SANDBOX/alice"
write_skill ../v1.py move_block "    return 1"
expect_ok skl edit move_block --file ../v1.py -m "first body"
expect_ok skl push
alice_v1=$(git rev-parse HEAD)
equals "$(git -C "$server" rev-parse main)" "$alice_v1" "server after the second push"
cd "$SANDBOX/bob"
expect_ok skl fetch --json
contains "$OUT" '"ref": "refs/remotes/origin/main"'
equals "$(git rev-parse refs/remotes/origin/main)" "$alice_v1" "bob's tracking ref after fetch"
expect_ok skl pull
contains "$OUT" "Fast-forward"
equals "$(cat skills/move_block.py)" "$(cat ../v1.py)" "bob's file after pull"

# The server refuses every update from now on.
cat >"$server/hooks/pre-receive" <<'EOF'
#!/bin/sh
echo "skills must pass review before they land on main" >&2
exit 1
EOF
chmod +x "$server/hooks/pre-receive"
cd "$SANDBOX/alice"
write_skill ../v2.py move_block "    return 2"
expect_ok skl edit move_block --file ../v2.py -m "second body"
expect_rc 1 skl push
contains "$ERR" "error: the remote rejected refs/heads/main:"
contains "$ERR" "rejected"
contains "$ERR" "remote: skills must pass review before they land on main" "hook output"
equals "$(git -C "$server" rev-parse main)" "$alice_v1" "server unchanged by a rejected push"
equals "$(git rev-parse refs/remotes/origin/main)" "$alice_v1" "tracking ref unchanged by a rejected push"
expect_rc 1 skl push --json
contains "$ERR" "the remote rejected refs/heads/main"

# Nothing listens: an environment error naming the URL.
dead=$(free_port)
expect_ok skl remote add dead "git://127.0.0.1:$dead/lib.git"
expect_rc 3 skl fetch dead
contains "$ERR" "git://127.0.0.1:$dead/lib.git"
cd "$SANDBOX"
expect_rc 3 skl clone "git://127.0.0.1:$dead/lib.git" nothing
contains "$ERR" "git://127.0.0.1:$dead/lib.git"
[ ! -e nothing ] || fail "a failed clone left a directory"
echo ok
