# skl config: the repository's and the user's settings, the environment over both, redaction,
# validation, and files readable by their owner only.
source "$(dirname "$0")/lib.sh"
export XDG_CONFIG_HOME="$SANDBOX/xdg"
unset SKL_LLM_MODEL SKL_LLM_BASE_URL SKL_LLM_API_KEY OPENAI_API_KEY SKL_EMBED_MODEL SKL_LLM_PROVIDER SKL_LLM_CASSETTE SKL_LLM_TIMEOUT_SEC

new_repo
expect_ok skl config --list
contains "$OUT" "llm.base_url = https://api.openai.com/v1    # default"
contains "$OUT" "llm.model = (unset)    # default"
expect_rc 1 skl config llm.model

expect_ok skl config --global llm.base_url http://127.0.0.1:11434/v1
expect_ok skl config llm.model llama3.1
expect_ok skl config llm.api_key sk-abcdefghijkl9876
expect_ok skl config llm.model
equals "$OUT" "llama3.1"
expect_ok skl config --list
contains "$OUT" "llm.base_url = http://127.0.0.1:11434/v1    # user $SANDBOX/xdg/skl/config.json"
contains "$OUT" "llm.model = llama3.1    # repository"
contains "$OUT" "llm.api_key = sk-…9876"
not_contains "$OUT" "abcdefghijkl"
expect_ok skl config llm.api_key --show-key
equals "$OUT" "sk-abcdefghijkl9876"
equals "$(stat -c %a .git/skl/config.json) $(stat -c %a "$SANDBOX/xdg/skl/config.json")" "600 600" "modes"
# The repository file is local: nothing committed, the working tree clean.
snapshot_repo
expect_ok skl status
same_repo

# The environment wins.
SKL_LLM_MODEL=from-env expect_ok skl config llm.model
equals "$OUT" "from-env"
SKL_LLM_API_KEY= OPENAI_API_KEY=sk-openai-0000 expect_ok skl config --list --json
equals "$(/usr/bin/python3 -c 'import json,sys; d=json.load(sys.stdin); print(d["llm.api_key"]["origin"], d["llm.model"]["origin"].split()[0])' <<<"$OUT")" \
  "env OPENAI_API_KEY repository" "OPENAI_API_KEY over the repository's key when SKL_LLM_API_KEY is unset"
SKL_LLM_API_KEY=sk-skl-1111 OPENAI_API_KEY=sk-openai-0000 expect_ok skl config llm.api_key --show-key
equals "$OUT" "sk-skl-1111" "SKL_LLM_API_KEY first"

# Bad input changes nothing.
before=$(cat .git/skl/config.json)
expect_rc 2 skl config llm.bogus 1
contains "$ERR" "unknown setting 'llm.bogus'"
expect_rc 2 skl config llm.timeout_sec soon
contains "$ERR" "llm.timeout_sec must be a number of seconds"
expect_rc 2 skl config llm.provider magic
expect_rc 2 skl config llm.base_url localhost:11434
equals "$(cat .git/skl/config.json)" "$before" "file unchanged"
SKL_LLM_TIMEOUT_SEC=never expect_rc 2 skl config --list
contains "$ERR" "\$SKL_LLM_TIMEOUT_SEC"
echo '{"llm.model": 3}' >.git/skl/config.json
expect_rc 2 skl config --list
contains "$ERR" "config.json: \$.llm.model: expected a string"

echo "$before" >.git/skl/config.json
expect_ok skl config --unset llm.model
expect_rc 1 skl config llm.model
expect_ok skl config llm.api_key
equals "$OUT" "sk-…9876" "other settings kept"

# Outside a repository only --global works.
cd "$SANDBOX"
expect_rc 2 skl config llm.model x
contains "$ERR" "use --global"
expect_ok skl config --global llm.model x
