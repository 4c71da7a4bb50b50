#!/usr/bin/python3
"""Generates a skl repository with N events, reproducibly, through `git fast-import`.

The history is what `skl` itself would have written (SPEC §4, repo_format/FORMAT.md): an init
commit with the exact skl.json of `skl init`, then propose / edit / mv / rm / revert events on a
library of skills, each with skl's subject, body and trailer block (Skl-Event, Skl-Skill,
Skl-Skill-Id, Skl-Renamed-From, Skl-Reverts), skills/<name>.py sources and canonical
skills/<name>.json records. Everything random comes from one seeded generator and every date is
fixed, so two runs with the same arguments give the same commit ids.

Commit ids are computed here as well (a revert names the commit it restores, as skl does), and the
generated tip is checked against what git computed: a mismatch means the stream and this script
disagree about the objects, and the run fails.

  bench/gen_repo.py --events 100000 --out DIR     # DIR/repo (a skl repository), DIR/manifest.json
  bench/gen_repo.py --events 2000 --stream        # the fast-import stream on stdout, nothing else
"""

import argparse
import bisect
import hashlib
import json
import math
import os
import random
import subprocess
import sys
import time

GENERATOR_VERSION = 2  # bump when the generated history changes (the bench cache key includes it)

# Exactly what `skl init` writes (canonical JSON of format::RepoConfig{}).
SKL_JSON = b"""{
  "format_version": 1,
  "primitive_api": "cap_options-1",
  "simulator": {
    "engine": "simbody"
  },
  "tolerances": {
    "xy_mm": 10.0,
    "yaw_deg": 5.0,
    "z_mm": 5.0
  }
}
"""

T0 = 1736154000  # 2025-01-06T09:00:00Z, first event

# Share of the events after the proposals (the rest are edits).
P_RM = 0.0002       # skl rm
P_RESTORE = 0.0001  # skl revert NAME of a removed skill
P_MV = 0.0005       # skl mv
P_REVERT = 0.06     # skl revert NAME@K

AUTHORS = [
    ("Ada Brennan", "ada.brennan@robotlab.example", "+0000"),
    ("Jonas M\u00fcller", "jonas.mueller@robotlab.example", "+0100"),
    ("Priya Raman", "priya@robotlab.example", "+0530"),
    ("Kenji Sato", "k.sato@robotlab.example", "+0900"),
    ("Maria Lopez", "mlopez@robotlab.example", "-0500"),
    ("ci-teacher", "ci@robotlab.example", "+0000"),
]

# ---- skill names --------------------------------------------------------------------------------

VERBS = ["move", "place", "stack", "pick", "push", "align", "sort", "rotate", "gather", "arrange",
         "swap", "lift", "slide", "center", "line_up", "group", "spread", "pile", "drop", "nudge"]
OBJECTS = ["block", "blocks", "cylinder", "cylinders", "tower", "row", "pair", "column",
           "smallest_block", "largest_block", "red_blocks", "blue_block", "objects", "ring"]
RELATIONS = ["next_to_reference", "on_top", "in_zone", "by_color", "left_of_reference",
             "right_of_reference", "behind_reference", "in_front_of_reference", "at_center",
             "along_edge", "by_size", "in_corner", "around_reference", "in_a_line", "between_two"]

PARAMS = {
    "next_to_reference": ["obj", "reference", "gap_m=0.005"],
    "on_top": ["obj", "base"],
    "in_zone": ["obj", "zone"],
    "by_color": ["objects", "color"],
    "left_of_reference": ["obj", "reference", "gap_m=0.01"],
    "right_of_reference": ["obj", "reference", "gap_m=0.01"],
    "behind_reference": ["obj", "reference", "gap_m=0.01"],
    "in_front_of_reference": ["obj", "reference", "gap_m=0.01"],
    "at_center": ["obj"],
    "along_edge": ["objects", "edge='left'"],
    "by_size": ["objects"],
    "in_corner": ["obj", "corner='back_left'"],
    "around_reference": ["objects", "reference", "radius_m=0.08"],
    "in_a_line": ["objects", "spacing_m=0.06"],
    "between_two": ["obj", "first", "second"],
}

SUMMARIES = {
    "next_to_reference": "Place {o} next to the reference object, leaving a small gap.",
    "on_top": "Put {o} on top of the base object, centred and aligned with its yaw.",
    "in_zone": "Move {o} into the zone, away from the zone's edges.",
    "by_color": "Handle {o} grouped by colour, one colour at a time.",
    "left_of_reference": "Place {o} to the left of the reference object (smaller y).",
    "right_of_reference": "Place {o} to the right of the reference object (larger y).",
    "behind_reference": "Place {o} behind the reference object (smaller x).",
    "in_front_of_reference": "Place {o} in front of the reference object (larger x).",
    "at_center": "Move {o} to the middle of the workspace.",
    "along_edge": "Line {o} up along one edge of the workspace.",
    "by_size": "Order {o} by footprint, largest first.",
    "in_corner": "Move {o} into a corner of the workspace.",
    "around_reference": "Arrange {o} in a circle around the reference object.",
    "in_a_line": "Arrange {o} in a straight line with even spacing.",
    "between_two": "Place {o} halfway between two other objects.",
}

COLORS = ["red", "green", "blue", "yellow", "orange", "purple"]

# ---- human texts ----------------------------------------------------------------------------------

EDIT_MESSAGES = [
    "leave a {mm} mm gap",
    "lift {cm} cm higher before moving",
    "check the grasp before lifting",
    "use the reference block's yaw",
    "handle an empty table",
    "place on the left side instead of the right",
    "approach the target from above",
    "stack in order of size, largest first",
    "report progress with say()",
    "fix the row spacing, it was off by one block",
    "call {other} instead of moving by hand",
    "clearer variable names",
    "skip objects that are already in place",
    "keep the held block level while moving",
    "the block slid off: put it {mm} mm further in",
    "release only after touching the target",
    "retry the pick once when the grasp fails",
    "use the bounding box, not the size, for the height",
    "centre on the zone instead of its corner",
    "do not move the reference object",
    "start from the objects nearest the robot",
    "tolerate a missing colour",
    "measure the gap between the faces, not the centres",
    "rotate by {deg} degrees to match the reference",
]
EDIT_DETAILS = [
    "The previous version dropped the block {mm} mm short of the target in three rollouts out of five.",
    "Seen on the task with four blue blocks and one red block: the second block landed on the first.",
    "Rollout showed the arm brushing the reference object on the way down.",
    "Asked for by the regression run: two earlier tasks of this skill failed with the old body.",
    "Matches what the other placement skills do, so the results compare.",
]
REVERT_MESSAGES = [
    "the {mm} mm gap broke stacking",
    "version {k} was more reliable",
    "the last edit made the earlier tasks fail",
    "back out the experiment",
]
MV_MESSAGES = ["clearer name", "matches the task wording", "name it after what it does"]
RM_MESSAGES = ["superseded by {other}", "no task uses it any more", "merged into {other}"]
PROPOSE_MESSAGES = [
    "needed for stacking",
    "needed for the tidy-up tasks",
    "building block for {other}",
    "requested in review",
    "the demo needs it",
]


def first_line(s, limit=72):
    """engine/skills.cpp first_line: first non-blank line, right-trimmed, shortened with '...'."""
    s = s.lstrip(" \t\n")
    if not s:
        return ""
    line = s.split("\n", 1)[0].rstrip(" \r")
    if len(line) > limit:
        line = line[: limit - 3] + "..."
    return line


def subject_for(verb, name, message, fallback):
    line = first_line(message)
    return "%s %s: %s" % (verb, name, line if line else fallback)


def format_message(subject, body, trailers):
    """repo_format/message.cpp format_message for the clean texts generated here."""
    out = subject + "\n"
    body = body.rstrip("\n\r ").lstrip("\n\r ")
    if body:
        out += "\n" + body + "\n"
    if trailers:
        out += "\n" + "".join("%s: %s\n" % kv for kv in trailers)
    return out


def canonical(obj):
    """repo_format canonical JSON: sorted keys, 2-space indent, final newline."""
    return (json.dumps(obj, indent=2, sort_keys=True, ensure_ascii=False) + "\n").encode()


def rfc3339(ts):
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(ts))


# ---- skill sources --------------------------------------------------------------------------------


class Skill:
    def __init__(self, sid, name, relation, obj, created):
        self.id = sid
        self.name = name
        self.relation = relation
        self.obj = obj
        self.params = PARAMS[relation]
        self.summary = SUMMARIES[relation].format(o=obj.replace("_", " "))
        self.body = None  # state of the body (render_body); None: the header only, as proposed
        self.status = "proposed"
        self.description = self.summary
        self.created = created
        self.live = True
        self.renamed = False
        self.removed_ever = False
        # (commit hex, name, record, body, docstring summary) per version, as engine/index.cpp counts them
        self.versions = []
        self.events = 0
        self.weight = 1.0

    def first_arg(self):
        return self.params[0].split("=")[0]

    def second_arg(self):
        return self.params[1].split("=")[0] if len(self.params) > 1 else self.first_arg()

    def docstring(self):
        args = "\n".join("        %s: %s" % (p.split("=")[0], ARG_DOCS.get(p.split("=")[0], "see above"))
                         for p in self.params)
        return ('    """%s\n\n    Args:\n%s\n\n    Returns:\n        True when every object ended where it '
                'should, False otherwise.\n    """\n' % (self.summary, args))

    def source(self):
        return self.render(self.name, self.summary, self.body)

    def render(self, name, summary, body):
        keep = self.summary
        self.summary = summary
        head = "def %s(%s):\n" % (name, ", ".join(self.params)) + self.docstring()
        self.summary = keep
        if not body:
            return head + "    ...\n"
        return head + "".join(line + "\n" for line in render_body(self, body))

    def meta(self):
        return {"created": self.created, "description": self.description, "format_version": 1,
                "id": self.id, "name": self.name, "status": self.status}


ARG_DOCS = {
    "obj": "the TaskObject to move.",
    "reference": "the TaskObject it is placed relative to; never moved.",
    "base": "the TaskObject to stack on.",
    "zone": "the zone TaskObject to place into.",
    "objects": "list of TaskObjects to arrange.",
    "color": "colour name, as get_object_color returns it.",
    "gap_m": "distance between the facing sides, in m.",
    "edge": "'left', 'right', 'back' or 'front'.",
    "corner": "a Workspace corner name such as 'back_left'.",
    "radius_m": "distance from the reference centre, in m.",
    "spacing_m": "distance between neighbouring centres, in m.",
    "first": "one neighbour.",
    "second": "the other neighbour.",
}


LIST_RELATIONS = {"by_color", "along_edge", "by_size", "around_reference", "in_a_line"}
SINGLE_FEATURES = ["guard", "lift", "yaw", "grasp_check", "retry", "say_progress", "say_done", "helper", "min_gap"]
LIST_FEATURES = ["guard", "yaw", "retry", "say_progress", "say_done", "helper", "sort_near", "skip_placed"]
CONSTANTS = {  # name: (choices); an edit moves one to a neighbouring value
    "lift_m": [0.05, 0.08, 0.1, 0.12, 0.15, 0.2, 0.25],
    "yaw_deg": [-90, -45, -30, -15, 15, 30, 45, 90],
    "retries": [2, 3, 4, 5],
    "margin_m": [0.02, 0.03, 0.04, 0.05, 0.06, 0.08],
    "spacing_m": [0.04, 0.05, 0.06, 0.07, 0.08, 0.1],
    "tol_m": [0.005, 0.008, 0.01, 0.015, 0.02],
    "min_gap_m": [0.002, 0.003, 0.004, 0.005, 0.008, 0.01],
    "dx_m": [-0.04, -0.02, 0.0, 0.02, 0.04],
    "dy_m": [-0.04, -0.02, 0.0, 0.02, 0.04],
}
SAY_VARIANTS = ["moving", "placing", "putting"]


def new_state(rng, skill, others):
    """The body of a first implementation: a few features on, constants at typical values."""
    features = SINGLE_FEATURES if skill.relation not in LIST_RELATIONS else LIST_FEATURES
    state = {k: rng.choice(v) for k, v in CONSTANTS.items()}
    state["features"] = frozenset(f for f in features if rng.random() < 0.35 and f != "helper")
    state["helper"] = rng.choice(others) if others else ""
    state["say"] = rng.choice(SAY_VARIANTS)
    return state


def mutate(rng, skill, others):
    """A hand edit: a constant moves, a feature comes or goes, another helper, other wording."""
    if not skill.body:
        return new_state(rng, skill, others)
    state = dict(skill.body)
    features = SINGLE_FEATURES if skill.relation not in LIST_RELATIONS else LIST_FEATURES
    r = rng.random()
    if r < 0.45:
        k = rng.choice(sorted(CONSTANTS))
        values = CONSTANTS[k]
        i = values.index(state[k]) + rng.choice([-1, 1])
        state[k] = values[min(max(i, 0), len(values) - 1)]
    elif r < 0.85:
        f = rng.choice(features)
        state["features"] = state["features"] ^ {f}
        if f == "helper" and not state["helper"] and others:
            state["helper"] = rng.choice(others)
    elif r < 0.95 and others:
        state["helper"] = rng.choice(others)
        state["features"] = state["features"] | {"helper"}
    else:
        state["say"] = rng.choice(SAY_VARIANTS)
    return state


def single_target(rel, a, b):
    """Lines computing `target` (a Pose) for a skill that moves one object."""
    side = {"next_to_reference": ("y", "+"), "right_of_reference": ("y", "+"), "left_of_reference": ("y", "-"),
            "behind_reference": ("x", "-"), "in_front_of_reference": ("x", "+")}
    if rel in side:
        axis, sign = side[rel]
        i = 1 if axis == "y" else 0
        x = "ref_pose.position.x" + (" %s offset" % sign if axis == "x" else "")
        y = "ref_pose.position.y" + (" %s offset" % sign if axis == "y" else "")
        return ["    ref_pose = get_object_pose(%s)" % b,
                "    offset = (size[%d] + get_object_size(%s)[%d]) / 2 + gap_m" % (i, b, i),
                "    target = Pose(Point3D(%s, %s, ref_pose.position.z), ref_pose.rotation)" % (x, y)]
    if rel == "on_top":
        return ["    base_pose = get_object_pose(%s)" % b,
                "    target = Pose(Point3D(base_pose.position.x, base_pose.position.y,",
                "                          base_pose.position.z + get_object_size(%s)[2]), base_pose.rotation)" % b]
    if rel == "in_zone":
        return ["    zone_pose = get_object_pose(%s)" % b,
                "    target = Pose(Point3D(zone_pose.position.x + {dx_m}, zone_pose.position.y + {dy_m},",
                "                          zone_pose.position.z), zone_pose.rotation)"]
    if rel == "at_center":
        return ["    middle = Workspace.middle",
                "    target = Pose(Point3D(middle.x + {dx_m}, middle.y + {dy_m}, pose.position.z), pose.rotation)"]
    if rel == "in_corner":
        return ["    c = getattr(Workspace, corner)",
                "    inward_x = {margin_m} if c.x < Workspace.middle.x else -{margin_m}",
                "    inward_y = {margin_m} if c.y < Workspace.middle.y else -{margin_m}",
                "    target = Pose(Point3D(c.x + inward_x, c.y + inward_y, pose.position.z), pose.rotation)"]
    # between_two
    return ["    p1 = get_object_pose(first).position",
            "    p2 = get_object_pose(second).position",
            "    target = Pose(Point3D((p1.x + p2.x) / 2, (p1.y + p2.y) / 2, pose.position.z), pose.rotation)"]


def list_setup(rel):
    if rel == "by_color":
        return ["    objects = [o for o in objects if get_object_color(o) == color]",
                "    start = Workspace.back_left"]
    if rel == "along_edge":
        return ["    y = Workspace.bounds[1][0] + {margin_m} if edge == 'left' else Workspace.bounds[1][1] - {margin_m}",
                "    start = Point3D(Workspace.bounds[0][0] + {margin_m}, y, 0.0)"]
    if rel == "by_size":
        return ["    objects = sorted(objects, key=lambda o: get_object_size(o)[0] * get_object_size(o)[1], reverse=True)",
                "    start = Workspace.back_left"]
    if rel == "around_reference":
        return ["    centre = get_object_pose(reference).position"]
    return ["    start = get_object_pose(objects[0]).position"]


def list_target(rel):
    if rel == "around_reference":
        return ["        angle = 2 * np.pi * i / len(objects)",
                "        target = Pose(Point3D(centre.x + radius_m * np.cos(angle), centre.y + radius_m * np.sin(angle),",
                "                              pose.position.z), pose.rotation)"]
    step = "spacing_m" if rel == "in_a_line" else "{spacing_m}"
    if rel == "along_edge":
        return ["        target = Pose(Point3D(start.x + i * %s, start.y, pose.position.z), pose.rotation)" % step]
    return ["        target = Pose(Point3D(start.x, start.y + i * %s, pose.position.z), pose.rotation)" % step]


def render_body(skill, st):
    """The body of a skill from its state: coherent code that calls the cap_options primitives."""
    f = st["features"]
    a, b = skill.first_arg(), skill.second_arg()
    rel = skill.relation
    out = []
    if rel not in LIST_RELATIONS:
        if "guard" in f:
            out += ["    if %s is None:" % a, '        say("no object to move")', "        return False"]
        out += ["    pose = get_object_pose(%s)" % a, "    size = get_object_size(%s)" % a]
        if "min_gap" in f and "gap_m" in skill.params[-1]:
            out += ["    gap_m = max(gap_m, {min_gap_m})  # thinner gaps made the blocks touch"]
        out += single_target(rel, a, b)
        if "yaw" in f:
            out += ["    target = Pose(target.position, Rotation.from_euler('z', {yaw_deg}, degrees=True) * target.rotation)"]
        if "lift" in f:
            out += ["    lift = Pose(Point3D(pose.position.x, pose.position.y, pose.position.z + {lift_m}))",
                    "    move_end_effector_to(lift)"]
        if "say_progress" in f:
            out += ['    say("%s %s")' % (st["say"], a)]
        if "retry" in f:
            out += ["    ok = False", "    for attempt in range({retries}):",
                    "        ok = put_first_on_second(get_object_pose(%s), target)" % a, "        if ok:",
                    "            break", '        say(f"attempt {{attempt + 1}} failed, retrying")']
        else:
            out += ["    ok = put_first_on_second(pose, target)"]
        if "grasp_check" in f:
            out += ["    if not ok and not check_grasp():", '        say("could not grasp %s")' % a,
                    "        return False"]
        if "helper" in f and st["helper"]:
            out += ["    ok = %s(%s, %s) and ok" % (st["helper"], a, b)]
    else:
        if "guard" in f:
            out += ["    if not objects:", '        say("nothing to arrange")', "        return False"]
        out += list_setup(rel)
        if "sort_near" in f:
            out += ["    objects = sorted(objects, key=lambda o: get_object_pose(o).position.x, reverse=True)"]
        out += ["    ok = True", "    for i, o in enumerate(objects):", "        pose = get_object_pose(o)"]
        out += list_target(rel)
        if "skip_placed" in f:
            out += ["        if np.linalg.norm(pose.position.np_vec - target.position.np_vec) < {tol_m}:",
                    "            continue"]
        if "yaw" in f:
            out += ["        target = Pose(target.position, Rotation.from_euler('z', {yaw_deg}, degrees=True))"]
        if "retry" in f:
            out += ["        for attempt in range({retries}):",
                    "            if put_first_on_second(get_object_pose(o), target):", "                break",
                    "        else:", "            ok = False"]
        else:
            out += ["        ok = put_first_on_second(pose, target) and ok"]
        if "say_progress" in f:
            out += ['        say(f"%s {{i + 1}} of {{len(objects)}}")' % st["say"]]
        if "helper" in f and st["helper"]:
            out += ["    if objects:", "        ok = %s(objects[-1], objects[0]) and ok" % st["helper"]]
    if "say_done" in f:
        out += ['    say("done")']
    out += ["    return ok"]
    values = {k: st[k] for k in CONSTANTS}
    return [line.format(**values) for line in out]


# ---- git objects ------------------------------------------------------------------------------------


def sha(kind, data):
    return hashlib.sha1(b"%s %d\0" % (kind, len(data)) + data).digest()


class Tree:
    """skills/ and the root, kept sorted as git sorts blob entries (byte order of the names)."""

    def __init__(self):
        self.names = []
        self.entries = {}

    def put(self, name, blob_sha):
        key = name.encode()
        if key not in self.entries:
            bisect.insort(self.names, key)
        self.entries[key] = b"100644 " + key + b"\0" + blob_sha

    def remove(self, name):
        key = name.encode()
        del self.entries[key]
        del self.names[bisect.bisect_left(self.names, key)]

    def sha(self):
        if not self.names:
            return None
        return sha(b"tree", b"".join(self.entries[k] for k in self.names))


# ---- the history ------------------------------------------------------------------------------------


class Generator:
    def __init__(self, events, seed, n_skills):
        self.rng = random.Random(seed)
        self.events = events
        self.n_skills = n_skills
        self.out = []
        self.out_size = 0
        self.sink = None
        self.skills_tree = Tree()
        self.config_sha = sha(b"blob", SKL_JSON)
        self.parent = None
        self.now = T0
        self.author = AUTHORS[0]
        self.skills = []  # in proposal order
        self.by_name = {}  # live names
        self.used_names = set()
        self.counts = {}
        self.tip = None

    # -- stream
    def emit(self, data):
        self.out.append(data)
        self.out_size += len(data)
        if self.out_size > (1 << 20):
            self.flush()

    def flush(self):
        self.sink.write(b"".join(self.out))
        self.out = []
        self.out_size = 0

    def commit(self, message, edits):
        """edits: [(path, bytes or None)]. Writes the commit to the stream and returns its id."""
        name, email, tz = self.author
        sig = ("%s <%s> %d %s" % (name, email, self.now, tz)).encode()
        msg = message.encode()
        for path, data in edits:
            if path == "skl.json":
                continue  # the same blob in every root tree
            stem = path[len("skills/"):]
            if data is None:
                self.skills_tree.remove(stem)
            else:
                self.skills_tree.put(stem, sha(b"blob", data))
        root = b""
        skills_sha = self.skills_tree.sha()
        if skills_sha:
            root += b"40000 skills\0" + skills_sha
        root += b"100644 skl.json\0" + self.config_sha
        body = b"tree " + sha(b"tree", root).hex().encode() + b"\n"
        if self.parent:
            body += b"parent " + self.parent.encode() + b"\n"
        body += b"author " + sig + b"\ncommitter " + sig + b"\nencoding UTF-8\n\n" + msg
        cid = sha(b"commit", body).hex()

        self.emit(b"commit refs/heads/main\nauthor " + sig + b"\ncommitter " + sig + b"\nencoding UTF-8\n")
        self.emit(b"data %d\n" % len(msg) + msg + b"\n")
        for path, data in edits:
            if data is None:
                self.emit(b"D " + path.encode() + b"\n")
            else:
                self.emit(b"M 100644 inline " + path.encode() + b"\ndata %d\n" % len(data) + data + b"\n")
        self.emit(b"\n")
        self.parent = cid
        return cid

    def skill_edits(self, s, old_name=None, remove=False):
        edits = []
        if old_name is not None:
            edits += [("skills/%s.py" % old_name, None), ("skills/%s.json" % old_name, None)]
        if remove:
            return [("skills/%s.py" % s.name, None), ("skills/%s.json" % s.name, None)]
        edits += [("skills/%s.py" % s.name, s.source().encode()), ("skills/%s.json" % s.name, canonical(s.meta()))]
        return edits

    def trailers(self, event, s):
        return [("Skl-Event", event), ("Skl-Skill", s.name), ("Skl-Skill-Id", s.id)]

    def count(self, event, s=None):
        self.counts[event] = self.counts.get(event, 0) + 1
        if s:
            s.events += 1

    def other_names(self, s, k=3):
        live = [n for n in self.by_name if n != s.name]
        return self.rng.sample(live, min(k, len(live)))

    def fill(self, template, s, **kw):
        others = self.other_names(s, 1)
        return template.format(mm=self.rng.choice([2, 3, 4, 5, 8, 10, 15]), cm=self.rng.choice([2, 3, 5, 10]),
                               deg=self.rng.choice([15, 30, 45, 90]), other=others[0] if others else "the new skill",
                               **kw)

    def new_name(self, relation=None, obj=None):
        """A fresh name (names are never reused): verb_object_relation; a rename keeps the last two."""
        rng = self.rng
        for _ in range(1000):
            rel = relation or rng.choice(RELATIONS)
            o = obj or rng.choice(OBJECTS)
            name = "%s_%s_%s" % (rng.choice(VERBS), o, rel)
            if name not in self.used_names:
                self.used_names.add(name)
                return name, rel, o
            relation = obj = None
        name = "skill_%d" % len(self.used_names)
        self.used_names.add(name)
        return name, relation or rng.choice(RELATIONS), obj or rng.choice(OBJECTS)

    # -- events
    def tick(self):
        """Advances the clock to the next event (and sometimes hands over to another person)."""
        self.now += int(self.rng.expovariate(1 / 240.0)) + 5
        if self.rng.random() < 0.04:
            self.author = self.rng.choice(AUTHORS)

    def init(self):
        self.emit(b"feature done\n")  # a truncated stream (a killed generator) then fails loudly
        self.commit(format_message("init skill repository", "", [("Skl-Event", "init")]), [("skl.json", SKL_JSON)])
        self.count("init")

    def propose(self):
        rng = self.rng
        self.tick()
        name, rel, obj = self.new_name()
        s = Skill("sk-%016x" % rng.getrandbits(64), name, rel, obj, rfc3339(self.now))
        s.weight = math.exp(rng.gauss(0, 0.7))
        message = self.fill(rng.choice(PROPOSE_MESSAGES), s) if rng.random() < 0.7 else ""
        subject = subject_for("propose", name, message, s.description)
        self.skills.append(s)
        self.by_name[name] = s
        self.commit(format_message(subject, message, self.trailers("propose", s)), self.skill_edits(s))
        self.count("propose", s)

    def edit(self, s):
        rng = self.rng
        self.tick()
        others = self.other_names(s)
        before = s.source()
        for _ in range(50):
            body = mutate(rng, s, others)
            s_body, s.body = s.body, body
            if s.source() != before:
                break
            s.body = s_body
        if s.source() == before:  # skl refuses an edit that changes nothing: always change something
            s.body = dict(s.body, features=s.body["features"] ^ {"say_done"})
        if rng.random() < 0.03:  # the docstring's first line changes, and with it the record's description
            base = SUMMARIES[s.relation].format(o=s.obj.replace("_", " "))
            s.summary = base if s.summary != base else base[:-1] + ", then report it with say()."
        if s.status == "proposed":
            s.status = "implemented"
        s.description = s.summary
        r = rng.random()
        message = ""
        if r < 0.8:
            message = self.fill(rng.choice(EDIT_MESSAGES), s)
            if rng.random() < 0.25:
                message += "\n\n" + self.fill(rng.choice(EDIT_DETAILS), s)
        subject = subject_for("edit", s.name, message, "new revision by hand")
        cid = self.commit(format_message(subject, message, self.trailers("edit", s)), self.skill_edits(s))
        s.versions.append((cid, s.name, s.meta(), dict(s.body), s.summary))
        self.count("edit", s)

    def revert(self, s):
        """skl revert NAME@K: version K's source under the current name, the record unchanged."""
        rng = self.rng
        current = s.source()
        choices = [k for k in range(1, len(s.versions) + 1) if self.version_source(s, k) != current]
        if not choices:
            return False
        self.tick()
        k = rng.choice(choices[-6:])
        vcid, _vname, _meta, body, summary = s.versions[k - 1]
        s.body = dict(body)
        s.summary = summary  # the docstring comes back with the source; the record keeps its description
        message = self.fill(rng.choice(REVERT_MESSAGES), s, k=k) if rng.random() < 0.5 else ""
        subject = subject_for("revert", s.name, message, "back to version %d (%s)" % (k, vcid[:10]))
        tr = self.trailers("revert", s) + [("Skl-Reverts", vcid)]
        edits = [("skills/%s.py" % s.name, s.source().encode()), ("skills/%s.json" % s.name, canonical(s.meta()))]
        cid = self.commit(format_message(subject, message, tr), edits)
        s.versions.append((cid, s.name, s.meta(), dict(s.body), s.summary))
        self.count("revert", s)
        return True

    def version_source(self, s, k):
        """Source of version k under the skill's current name (engine rename_def)."""
        _cid, _vname, _meta, body, summary = s.versions[k - 1]
        return s.render(s.name, summary, body)

    def mv(self, s):
        rng = self.rng
        self.tick()
        old = s.name
        new, _, _ = self.new_name(s.relation, s.obj)
        s.name = new
        s.renamed = True
        del self.by_name[old]
        self.by_name[new] = s
        message = rng.choice(MV_MESSAGES) if rng.random() < 0.5 else ""
        subject = "mv %s %s" % (old, new) + (": " + first_line(message) if message else "")
        tr = self.trailers("mv", s) + [("Skl-Renamed-From", old)]
        self.commit(format_message(subject, message, tr), self.skill_edits(s, old_name=old))
        self.count("mv", s)

    def rm(self, s):
        rng = self.rng
        self.tick()
        message = self.fill(rng.choice(RM_MESSAGES), s) if rng.random() < 0.6 else ""
        subject = "rm %s" % s.name + (": " + first_line(message) if message else "")
        self.commit(format_message(subject, message, self.trailers("rm", s)), self.skill_edits(s, remove=True))
        s.live = False
        s.removed_ever = True
        del self.by_name[s.name]
        self.count("rm", s)

    def restore(self, s):
        """skl revert NAME on a removed skill: its last version, with that version's record."""
        n = len(s.versions)
        vcid, vname, meta, body, summary = s.versions[-1]
        if vname in self.by_name:
            return False
        self.tick()
        s.name, s.body, s.summary = vname, dict(body), summary
        s.status, s.description, s.created = meta["status"], meta["description"], meta["created"]
        message = ""
        subject = subject_for("revert", s.name, message, "back to version %d (%s)" % (n, vcid[:10]))
        tr = self.trailers("revert", s) + [("Skl-Reverts", vcid)]
        cid = self.commit(format_message(subject, message, tr), self.skill_edits(s))
        s.live = True
        self.by_name[s.name] = s
        s.versions.append((cid, s.name, s.meta(), dict(s.body), s.summary))
        self.count("revert", s)
        return True

    def run(self, sink):
        self.sink = sink
        rng = self.rng
        self.init()
        n = self.events
        # Proposals: a first handful, then spread over the first 60% of the history.
        total = self.n_skills + self.n_skills // 10
        span = max(total + 12, int(n * 0.6))
        first = min(10, total)
        proposals = set(range(1, first + 1)) | set(rng.sample(range(first + 1, span), total - first))
        removed = []  # skills rm'd, in the order they were removed
        live, cum = [], []

        def relist():
            nonlocal live, cum
            live = [s for s in self.skills if s.live]
            cum, acc = [], 0.0
            for s in live:
                acc += s.weight
                cum.append(acc)

        for i in range(1, n):
            if i in proposals or not live:
                self.propose()
                relist()
                continue
            r = rng.random()
            if r < P_RM and len(live) > 20:
                s = rng.choice(live)
                self.rm(s)
                removed.append(s)
                relist()
                continue
            if r < P_RM + P_RESTORE and removed:
                s = removed.pop(rng.randrange(len(removed)))
                if s.versions and self.restore(s):
                    relist()
                    continue
            if r < P_RM + P_RESTORE + P_MV:
                self.mv(rng.choice(live))
                continue
            s = rng.choices(live, cum_weights=cum)[0]
            if r < P_RM + P_RESTORE + P_MV + P_REVERT and len(s.versions) >= 2 and self.revert(s):
                continue
            self.edit(s)
        self.flush()
        self.tip = self.parent

    def manifest(self, seed):
        plain = sorted((s for s in self.skills if s.live and not s.renamed and not s.removed_ever),
                       key=lambda s: (s.events, s.name))
        typical = plain[len(plain) // 2] if plain else None
        counts = sorted(s.events for s in self.skills)
        return {
            "generator_version": GENERATOR_VERSION,
            "seed": seed,
            "events": self.events,
            "tip": self.tip,
            "event_counts": dict(sorted(self.counts.items())),
            "skills_proposed": len(self.skills),
            "skills_live": sum(1 for s in self.skills if s.live),
            "events_per_skill": {"min": counts[0], "median": counts[len(counts) // 2], "max": counts[-1]}
            if counts else {},
            "typical_skill": {"name": typical.name, "id": typical.id, "events": typical.events} if typical else None,
        }


def run(cmd, **kw):
    subprocess.run(cmd, check=True, **kw)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--events", type=int, default=100000, help="number of events (commits), init included")
    ap.add_argument("--seed", type=int, default=20260101, help="seed of the one random generator")
    ap.add_argument("--skills", type=int, default=200, help="skills in the library (about 10%% more are proposed)")
    ap.add_argument("--out", help="directory to create: OUT/repo and OUT/manifest.json")
    ap.add_argument("--stream", action="store_true", help="write the fast-import stream to stdout and stop")
    a = ap.parse_args()
    if a.events < 2:
        ap.error("--events must be at least 2")
    gen = Generator(a.events, a.seed, a.skills)
    if a.stream:
        gen.run(sys.stdout.buffer)
        print("tip %s" % gen.tip, file=sys.stderr)
        return 0
    if not a.out:
        ap.error("give --out DIR or --stream")
    if os.path.exists(a.out):
        ap.error("'%s' exists; remove it first" % a.out)
    repo = os.path.join(a.out, "repo")
    os.makedirs(a.out)
    env = dict(os.environ, GIT_CONFIG_NOSYSTEM="1", GIT_CONFIG_GLOBAL="/dev/null")
    t = time.monotonic()
    run(["git", "init", "-q", "-b", "main", repo], env=env)
    fi = subprocess.Popen(["git", "-C", repo, "fast-import", "--quiet", "--done"], stdin=subprocess.PIPE, env=env)
    gen.run(fi.stdin)
    fi.stdin.write(b"done\n")
    fi.stdin.close()
    if fi.wait() != 0:
        sys.exit("error: git fast-import failed")
    got = subprocess.run(["git", "-C", repo, "rev-parse", "refs/heads/main"], check=True, env=env,
                         capture_output=True, text=True).stdout.strip()
    if got != gen.tip:
        sys.exit("error: git built tip %s, the generator computed %s: the stream and the generator disagree"
                 % (got, gen.tip))
    print("fast-import: %d commits in %.1f s" % (a.events, time.monotonic() - t), file=sys.stderr)
    # A packed repository with a commit-graph, as `git gc` leaves it. Generation v1, because
    # libgit2 1.5 ignores git's default v2 file (LIBGIT2-NOTES.md) and git reads v1 just as well.
    run(["git", "-C", repo, "-c", "gc.writeCommitGraph=false", "gc", "--quiet", "--prune=now"], env=env)
    run(["git", "-C", repo, "-c", "commitGraph.generationVersion=1", "commit-graph", "write", "--reachable"],
        env=env)
    run(["git", "-C", repo, "reset", "--quiet", "--hard", "main"], env=env)
    with open(os.path.join(a.out, "manifest.json"), "w") as f:
        json.dump(gen.manifest(a.seed), f, indent=2, sort_keys=True)
        f.write("\n")
    print("generated %s (tip %s) in %.1f s" % (repo, gen.tip, time.monotonic() - t), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
