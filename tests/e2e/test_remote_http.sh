# clone, push, pull over smart HTTP: lighttpd + git-http-backend on loopback, and a push the
# server's pre-receive hook rejects.
source "$(dirname "$0")/lib.sh"

lighttpd=$(command -v lighttpd || echo /usr/sbin/lighttpd)
[ -x "$lighttpd" ] || fail "lighttpd is missing: run 'bash scripts/install-deps.sh'"
backend=/usr/lib/git-core/git-http-backend
[ -x "$backend" ] || fail "$backend is missing (package git)"

# wait_for_port PORT PID: polls until the server accepts connections (fails if it died).
wait_for_port() {
  local port=$1 pid=$2 i
  for i in $(seq 1 200); do
    if (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null; then return 0; fi
    kill -0 "$pid" 2>/dev/null || { cat "$SANDBOX/server.log" "$SANDBOX/lighttpd.err" >&2 || true; fail "the server exited before listening on $port"; }
    sleep 0.05
  done
  fail "nothing listens on 127.0.0.1:$port after 10 s"
}

mkdir -p "$SANDBOX/srv" "$SANDBOX/www"
git init -q --bare "$SANDBOX/srv/lib.git"
git -C "$SANDBOX/srv/lib.git" config http.receivepack true
server="$SANDBOX/srv/lib.git"
port=$(free_port)
cat >"$SANDBOX/lighttpd.conf" <<EOF
server.modules = ("mod_alias", "mod_cgi", "mod_setenv")
server.bind = "127.0.0.1"
server.port = $port
server.document-root = "$SANDBOX/www"
server.errorlog = "$SANDBOX/lighttpd.err"
alias.url = ("/git" => "$backend")
\$HTTP["url"] =~ "^/git" {
  cgi.assign = ("" => "")
  setenv.add-environment = (
    "GIT_PROJECT_ROOT" => "$SANDBOX/srv",
    "GIT_HTTP_EXPORT_ALL" => "",
    "HOME" => "$HOME"
  )
}
EOF
"$lighttpd" -D -f "$SANDBOX/lighttpd.conf" >"$SANDBOX/server.log" 2>&1 &
pid=$!
on_exit "kill $pid"
wait_for_port "$port" "$pid"
url="http://127.0.0.1:$port/git/lib.git"

# Alice publishes.
new_repo alice
write_skill ../h.py move_block "    ..."
expect_ok skl propose move_block --header ../h.py -m "needed for stacking"
expect_ok skl remote add origin "$url"
expect_ok skl push -u
contains "$OUT" "[new branch]"
equals "$(git -C "$server" rev-parse main)" "$(git rev-parse HEAD)" "server main after push over http"
contains "$(git -C "$server" log --format=%s main)" "propose move_block: needed for stacking" "server git log"

# Bob clones, Alice changes, Bob pulls.
cd "$SANDBOX"
expect_ok skl clone "$url" bob
equals "$(git -C bob rev-parse HEAD)" "$(git -C "$server" rev-parse main)" "bob after clone over http"
cd "$SANDBOX/alice"
write_skill ../v1.py move_block "    return 1"
expect_ok skl edit move_block --file ../v1.py -m "first body"
expect_ok skl push
alice_v1=$(git rev-parse HEAD)
equals "$(git -C "$server" rev-parse main)" "$alice_v1" "server after the second push"
cd "$SANDBOX/bob"
expect_ok skl pull
contains "$OUT" "Fast-forward"
equals "$(git rev-parse HEAD)" "$alice_v1" "bob after pull over http"
equals "$(cat skills/move_block.py)" "$(cat ../v1.py)" "bob's file after pull"

# Bob's own change goes back the same way.
write_skill ../g.py grip "    ..."
expect_ok skl propose grip --header ../g.py -m "bob's gripper skill"
expect_ok skl push
equals "$(git -C "$server" rev-parse main)" "$(git rev-parse HEAD)" "server after bob's push"

# The server refuses every update from now on.
cat >"$server/hooks/pre-receive" <<'EOF'
#!/bin/sh
echo "skills must pass review before they land on main" >&2
exit 1
EOF
chmod +x "$server/hooks/pre-receive"
cd "$SANDBOX/alice"
expect_ok skl pull
write_skill ../v2.py move_block "    return 2"
expect_ok skl edit move_block --file ../v2.py -m "second body"
before=$(git -C "$server" rev-parse main)
expect_rc 1 skl push
contains "$ERR" "error: the remote rejected refs/heads/main:"
contains "$ERR" "remote: skills must pass review before they land on main" "hook output"
equals "$(git -C "$server" rev-parse main)" "$before" "server unchanged by a rejected push"
equals "$(git rev-parse refs/remotes/origin/main)" "$before" "tracking ref unchanged by a rejected push"

# A repository the server does not have: an environment error naming the URL.
cd "$SANDBOX"
expect_rc 3 skl clone "http://127.0.0.1:$port/git/nosuch.git" nosuch
contains "$ERR" "http://127.0.0.1:$port/git/nosuch.git"
[ ! -e nosuch ] || fail "a failed clone left a directory"
echo ok
