# skl scene new | show | render: specs to scene files, what a scene holds, pictures; no repository.
source "$(dirname "$0")/lib.sh"
mkdir work && cd work

py() { /usr/bin/python3 -c "$@"; }
png_size() { # png_size FILE: "WIDTHxHEIGHT" from the IHDR chunk, or fails
  py 'import struct, sys
d = open(sys.argv[1], "rb").read(24)
assert d[:8] == b"\x89PNG\r\n\x1a\n" and d[12:16] == b"IHDR", "not a PNG"
print("%dx%d" % struct.unpack(">II", d[16:24]))' "$1"
}

# new: stdout by default, canonical JSON, the same for the same seed.
spec="4 blue blocks, 1 red block, 2 small green cubes, 1 zone, 1 beam"
expect_ok skl scene new "$spec"
contains "$ERR" "made 9 objects (seed 0)"
stdout_scene=$OUT
equals "$(py 'import json, sys; d = json.load(sys.stdin); print(d["format_version"], len(d["objects"]), "name" in d)' <<<"$OUT")" \
  "1 9 False" "format_version, objects, no name"
equals "$(py 'import json, sys; print(",".join(o["id"] for o in json.load(sys.stdin)["objects"]))' <<<"$OUT")" \
  "blue_block_1,blue_block_2,blue_block_3,blue_block_4,red_block_1,green_cube_1,green_cube_2,zone_1,beam_1" "ids"
equals "$(py 'import json, sys; t = sys.stdin.read(); print(t == json.dumps(json.loads(t), indent=2, sort_keys=True) + "\n")' <<<"$OUT")" \
  "True" "canonical JSON"

expect_ok skl scene new "$spec" --seed 0 --out table.json
equals "$OUT" "" "stdout with --out"
contains "$ERR" "wrote table.json: 9 objects (seed 0)"
equals "$(cat table.json)" "$stdout_scene" "file = stdout, seed 0 the default"
expect_ok skl scene new "$spec" --seed 7 --out seven.json --name seven --json
equals "$(py 'import json, sys; d = json.load(sys.stdin); print(d["path"], d["objects"], d["seed"], d["name"])' <<<"$OUT")" \
  "seven.json 9 7 seven" "--json summary"
cmp -s table.json seven.json && fail "seed 7 gave the same scene as seed 0"
equals "$(py 'import json; print(json.load(open("seven.json"))["name"])')" "seven" "--name"
expect_ok skl scene new "$spec" --seed 7 --name seven
equals "$OUT" "$(cat seven.json)" "same spec and seed, same scene"

# Refuses an existing --out without --force; the file is unchanged.
cp table.json table.before
expect_rc 2 skl scene new "3 red blocks" --out table.json
contains "$ERR" "error: 'table.json' already exists"
contains "$ERR" "hint: use --force"
cmp -s table.json table.before || fail "a refused new changed table.json"
expect_ok skl scene new "3 red blocks" --out table.json --force
equals "$(py 'import json; print(len(json.load(open("table.json"))["objects"]))')" "3" "--force overwrote"
[ -z "$(ls -A . | grep skl-tmp || true)" ] || fail "temp files left: $(ls -A)"
cp table.before table.json

# Bad specs and names: exit 2, the message names the word, nothing written.
expect_rc 2 skl scene new "4 blue blocks, 3 purpl blocks" --out bad.json
contains "$ERR" "error: cannot read the scene spec: unknown word 'purpl' in item 2 ('3 purpl blocks')"
contains "$ERR" "did you mean 'purple'?"
[ ! -e bad.json ] || fail "bad.json written for a bad spec"
expect_rc 2 skl scene new ""
contains "$ERR" "the scene spec is empty"
expect_rc 2 skl scene new "3 red"
contains "$ERR" "no object type in item 1 ('3 red')"
expect_rc 2 skl scene new "61 blocks"
contains "$ERR" "at most 60"
expect_rc 1 skl scene new "60 big beams"
contains "$ERR" "cannot place 60 objects without overlap"
expect_rc 2 skl scene new "1 block" --name "bad name"
contains "$ERR" "invalid scene name 'bad name'"
expect_rc 2 skl scene new "1 block" --seed -1
contains "$ERR" "--seed: expected a number from 0"

# show: objects and relations, text and JSON, from a file or stdin.
cat >stack.json <<'JSON'
{
  "format_version": 1,
  "name": "stack",
  "objects": [
    {"id": "blue_block_1", "type": "block", "color": "blue", "size": [0.04, 0.04, 0.04],
     "position": [0.5, 0.0, 0.019], "quaternion": [0, 0, 0, 1]},
    {"id": "red_block_1", "type": "block", "color": "red", "size": [0.04, 0.04, 0.04],
     "position": [0.5, 0.0, 0.059], "quaternion": [0, 0, 0.3826834323650898, 0.9238795325112867]},
    {"id": "green_cube_1", "type": "block", "color": "green", "size": [0.03, 0.03, 0.03],
     "position": [0.5, 0.047, 0.014], "quaternion": [0, 0, 0, 1]},
    {"id": "zone_1", "type": "zone", "color": null, "size": [0.12, 0.12, 0.001],
     "position": [0.4, -0.3, -0.0005], "quaternion": [0, 0, 0, 1], "category": "fixed"},
    {"id": "yellow_block_1", "type": "block", "color": "yellow", "size": [0.04, 0.04, 0.04],
     "position": [0.41, -0.29, 0.019], "quaternion": [0, 0, 0, 1]}
  ]
}
JSON
expect_ok skl scene show stack.json
contains "$OUT" "scene stack: 5 objects"
contains "$OUT" "ID "
matches() { # matches TEXT REGEX: some line of TEXT matches the extended regex
  grep -qE -- "$2" <<<"$1" || { echo "--- text was:" >&2; echo "$1" >&2; fail "no line matches '$2'"; }
}
matches "$OUT" '^ID +TYPE +COLOUR +SIZE \(cm\) +POSITION \(m\) +YAW \(deg\)$'
matches "$OUT" '^red_block_1 +block +red +4 x 4 x 4 +0\.500 0\.000 0\.059 +45\.0$'
matches "$OUT" '^green_cube_1 +block +green +3 x 3 x 3 +0\.500 0\.047 0\.014 +0\.0$'
matches "$OUT" '^zone_1 +zone +- +12 x 12 x 0\.1 +0\.400 -0\.300 -0\.001 +0\.0$'
contains "$OUT" "relations:"
contains "$OUT" "  red block on blue block"
contains "$OUT" "  yellow block in zone 'zone_1'"
contains "$OUT" "  blue block next to green cube (12 mm)"
expect_ok skl scene show --json stack.json
equals "$(py 'import json, sys
d = json.load(sys.stdin)
print(d["name"], len(d["objects"]), " ".join("%s:%s:%s:%.3f" % (r["kind"], r["a"], r["b"], r["distance"]) for r in d["relations"]))' <<<"$OUT")" \
  "stack 5 on:red_block_1:blue_block_1:0.000 in:yellow_block_1:zone_1:0.000 next_to:blue_block_1:green_cube_1:0.012" "show --json"
expect_ok skl scene show - <stack.json
contains "$OUT" "red block on blue block" "show from stdin"
expect_ok skl scene show table.json
contains "$OUT" "scene: 9 objects"

# Errors of show: a missing file, malformed JSON, a bad field (its JSON path).
expect_rc 2 skl scene show nosuch.json
contains "$ERR" "error: no scene file 'nosuch.json'"
contains "$ERR" "hint: make one with 'skl scene new"
printf '{"format_version": 1, "objects": [' >broken.json
expect_rc 2 skl scene show broken.json
contains "$ERR" "broken.json: invalid JSON at line 1"
py 'import json; d = json.load(open("stack.json")); d["objects"][2]["size"] = [0.03, -1, 0.03]; json.dump(d, open("badfield.json", "w"))'
expect_rc 2 skl scene show badfield.json
contains "$ERR" 'badfield.json: $.objects[2].size'
expect_rc 2 skl scene render broken.json --out x.png
[ ! -e x.png ] || fail "x.png written for a broken scene"

# render: a PNG of the right size, top and perspective, from stdin too.
expect_ok skl scene render stack.json --out top.png
contains "$ERR" "wrote top.png (640x480, top view)"
equals "$(png_size top.png)" "640x480" "top.png size"
expect_ok skl scene render table.json -o persp.png --view perspective --width 320 --height 200
contains "$ERR" "wrote persp.png (320x200, perspective view)"
equals "$(png_size persp.png)" "320x200" "persp.png size"
skl scene new "2 red blocks, 1 green zone" --seed 3 2>/dev/null | skl scene render - --out piped.png 2>/dev/null
equals "$(png_size piped.png)" "640x480" "piped.png size"
expect_rc 2 skl scene render stack.json --out v.png --view sideways
expect_rc 2 skl scene render stack.json --out v.png --width 5
expect_rc 2 skl scene render stack.json
[ ! -e v.png ] || fail "v.png written for bad options"

# Works inside a repository too, and needs none (we ran outside one so far).
cd "$SANDBOX"
new_repo
expect_ok skl scene new "1 red block" --out scenes-one.json
expect_ok skl scene show scenes-one.json
contains "$OUT" "red_block_1"

# A group without a subcommand is a usage error.
expect_rc 2 skl scene
echo ok
