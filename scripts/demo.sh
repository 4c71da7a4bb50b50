#!/usr/bin/env bash
# The demo of what skl does today: a skill repository built from scratch, its history, a branch
# with a conflicting change, the merge stopped and resolved, a revert and an undo. Everything runs
# on real files in a fresh directory that is kept for you to explore with skl and with plain git.
# (Teaching with the simulator and the replay LLM joins this demo with their issues.)
set -euo pipefail
skl=${1:-build/cli/skl}
skl=$(cd "$(dirname "$skl")" && pwd)/$(basename "$skl")
demo=${SKL_DEMO_DIR:-$(mktemp -d /tmp/skl-demo.XXXXXX)}
export GIT_AUTHOR_NAME=${GIT_AUTHOR_NAME:-"skl demo"} GIT_AUTHOR_EMAIL=${GIT_AUTHOR_EMAIL:-"demo@skl.invalid"}
export GIT_COMMITTER_NAME=$GIT_AUTHOR_NAME GIT_COMMITTER_EMAIL=$GIT_AUTHOR_EMAIL

step() { printf '\n\033[1m$ %s\033[0m\n' "$*"; "$@"; }
src() { mkdir -p "$demo/src"; cat >"$demo/src/$1"; echo "$demo/src/$1"; }

step "$skl" init "$demo/library"
cd "$demo/library"

header=$(src move_header.py <<'PY'
def move_block_next_to_reference(block, reference, direction=(0, 1, 0), gap=0.0):
    """Place `block` beside `reference`, on the side given by `direction` (a unit vector in the
    table plane), leaving `gap` metres between their faces."""
PY
)
step "$skl" propose move_block_next_to_reference --header "$header" -m "needed for arranging blocks in rows"

v1=$(src move_v1.py <<'PY'
def move_block_next_to_reference(block, reference, direction=(0, 1, 0), gap=0.0):
    """Place `block` beside `reference`, on the side given by `direction` (a unit vector in the
    table plane), leaving `gap` metres between their faces."""
    ref_pose = get_object_pose(reference)
    offset = (get_object_size(reference)[1] + get_object_size(block)[1]) / 2 + gap
    place = Pose(ref_pose.position.translate(Point3D(*(np.array(direction) * offset))), ref_pose.rotation)
    put_first_on_second(get_object_pose(block), place)
PY
)
step "$skl" edit move_block_next_to_reference --file "$v1" -m "first implementation"

v2=$(src move_v2.py <<'PY'
def move_block_next_to_reference(block, reference, direction=(0, 1, 0), gap=0.005):
    """Place `block` beside `reference`, on the side given by `direction` (a unit vector in the
    table plane), leaving `gap` metres between their faces (default 5 mm)."""
    ref_pose = get_object_pose(reference)
    offset = (get_object_size(reference)[1] + get_object_size(block)[1]) / 2 + gap
    place = Pose(ref_pose.position.translate(Point3D(*(np.array(direction) * offset))), ref_pose.rotation)
    put_first_on_second(get_object_pose(block), place)
PY
)
step "$skl" edit move_block_next_to_reference --file "$v2" -m "leave a 5 mm gap so the blocks do not touch"

row=$(src row.py <<'PY'
def build_row(blocks):
    """Put `blocks` in a row, each next to the previous one."""
    for previous, block in zip(blocks, blocks[1:]):
        move_block_next_to_reference(block, previous)
PY
)
step "$skl" propose build_row --header "$row" -m "rows of blocks"
step "$skl" status
step "$skl" log --oneline --graph
step "$skl" diff move_block_next_to_reference@1 move_block_next_to_reference@2

step "$skl" switch -c wide-gaps
v3=$(src move_v3.py <<'PY'
def move_block_next_to_reference(block, reference, direction=(0, 1, 0), gap=0.02):
    """Place `block` beside `reference`, on the side given by `direction` (a unit vector in the
    table plane), leaving `gap` metres between their faces (default 2 cm)."""
    ref_pose = get_object_pose(reference)
    offset = (get_object_size(reference)[1] + get_object_size(block)[1]) / 2 + gap
    place = Pose(ref_pose.position.translate(Point3D(*(np.array(direction) * offset))), ref_pose.rotation)
    put_first_on_second(get_object_pose(block), place)
PY
)
step "$skl" edit move_block_next_to_reference --file "$v3" -m "wider gaps for the big gripper"
step "$skl" switch main
v4=$(src move_v4.py <<'PY'
def move_block_next_to_reference(block, reference, direction=(0, 1, 0), gap=0.005):
    """Place `block` beside `reference`, on the side given by `direction` (a unit vector in the
    table plane), leaving `gap` metres between their faces (default 5 mm)."""
    ref_pose = get_object_pose(reference)
    offset = (get_object_size(reference)[1] + get_object_size(block)[1]) / 2 + gap
    place = Pose(ref_pose.position.translate(Point3D(*(np.array(direction) * offset))), ref_pose.rotation)
    put_first_on_second(get_object_pose(block), place)
    say(f"placed {block.id} next to {reference.id}")
PY
)
step "$skl" edit move_block_next_to_reference --file "$v4" -m "report what was placed"

echo; echo "# both branches changed the same skill: the merge stops and changes nothing"
step "$skl" merge wide-gaps || true
step "$skl" status
resolved=$(src move_resolved.py <<'PY'
def move_block_next_to_reference(block, reference, direction=(0, 1, 0), gap=0.02):
    """Place `block` beside `reference`, on the side given by `direction` (a unit vector in the
    table plane), leaving `gap` metres between their faces (default 2 cm)."""
    ref_pose = get_object_pose(reference)
    offset = (get_object_size(reference)[1] + get_object_size(block)[1]) / 2 + gap
    place = Pose(ref_pose.position.translate(Point3D(*(np.array(direction) * offset))), ref_pose.rotation)
    put_first_on_second(get_object_pose(block), place)
    say(f"placed {block.id} next to {reference.id}")
PY
)
step "$skl" edit move_block_next_to_reference --file "$resolved"
step "$skl" merge --continue
step "$skl" log --oneline --graph

echo; echo "# revert to version 2, then undo the revert"
step "$skl" revert move_block_next_to_reference@2 -m "2 cm is too wide after all"
step "$skl" show move_block_next_to_reference
step "$skl" undo
step "$skl" op log -n 3
step git log --format='%h %s%n%(trailers:only)' -n 3
step "$skl" fsck

echo; echo "# a tabletop scene for the simulator, from a compact spec; its objects, relations and picture"
step "$skl" scene new "4 blue blocks, 1 red block, 2 small green cubes, 1 zone, 1 beam" --seed 7 --out "$demo/table.json"
step "$skl" scene show "$demo/table.json"
step "$skl" scene render "$demo/table.json" --view perspective --out "$demo/table.png"

echo; echo "# run task code on it in the sandboxed simulator, calling the library's skill"
cat >"$demo/task.py" <<'PY'
objs = get_objects()
red = [o for o in objs if o.color == "red"][0]
blue = [o for o in objs if o.color == "blue"][0]
move_block_next_to_reference(red, blue)
PY
step "$skl" exec --scene "$demo/table.json" --code "$demo/task.py" --render "$demo/rollout"

printf '\nThe demo repository is %s/library — try skl log, skl show, skl diff there, or plain git.\n' "$demo"
