#!/usr/bin/env bash
# skl completion: the bash script, sourced into a real bash, completes subcommands, flags, and the
# repository's skill names, task ids, saved scenes, open session ids and branches; a choice
# option's values; files where a file is asked for; nothing is written. The zsh and fish scripts
# call the same helper.
source "$(dirname "$0")/lib.sh"
new_repo
printf 'def stack_on(obj, base):\n    """Put obj on top of base."""\n' >"$SANDBOX/h.py"
expect_ok skl propose stack_on --header "$SANDBOX/h.py" -m "stacking"
expect_ok skl branch experiment
mkdir -p scenes
expect_ok skl scene new "2 red blocks" --out scenes/two_red.json
BEFORE=$(git rev-parse HEAD)

expect_ok skl completion bash
SCRIPT="$OUT"
contains "$SCRIPT" "complete -F _skl skl"
expect_ok skl completion zsh
contains "$OUT" "#compdef skl"
expect_ok skl completion fish
contains "$OUT" "complete -c skl"
expect_rc 2 skl completion tcsh

# What bash would offer: COMP_WORDS as the line typed so far, the last word the one completed.
offer() {
  PATH="$(dirname "$SKL"):$PATH" bash -c '
    eval "$1"; shift
    COMP_WORDS=(skl "$@"); COMP_CWORD=$#
    _skl
    printf "%s\n" "${COMPREPLY[@]}"' _ "$SCRIPT" "$@"
}
equals "$(offer te)" "$(printf 'teach\ntest')" "subcommands"
contains "$(offer teach '')" "stack_on" "a skill name"
contains "$(offer show st)" "stack_on"
contains "$(offer test --tri)" "--trials" "a flag of the command"
contains "$(offer test --physics '')" "physical" "a choice's values"
contains "$(offer switch '')" "experiment" "a branch"
contains "$(offer teach stack_on --scene '')" "two_red" "a saved scene"
contains "$(offer teach stack_on --scene '')" "scenes" "and files, for a scene file"
not_contains "$(offer teach '')" "__files__"
equals "$(git rev-parse HEAD)" "$BEFORE" "completing changes nothing"
# Outside a repository: the commands and flags, no values, no error.
cd "$SANDBOX"
equals "$(offer te)" "$(printf 'teach\ntest')" "outside a repository"
equals "$(offer teach '')" "" "no skills outside a repository"
