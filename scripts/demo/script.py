#!/usr/bin/python3
"""Writes the scripted answers of skl demo (a JSON script for tests/support/llm_server.py).

These answers were written by the skl developers to show the teaching loop; they are not a
model's. scripts/record-demo.sh serves them, runs `skl demo --record` and labels every line of the
resulting cassette (scripts/demo/cassette.jsonl) as scripted.
"""
import json
import sys


def answer(body, mark, task):
    code = (
        "def place_next_to(obj, ref, gap=0.01):\n"
        '    """Put obj on the right of ref (larger y), leaving `gap` metres between them."""\n'
        f"    # {mark}\n"
        "    p = get_object_pose(ref).position\n"
        f"{body}"
        "    put_first_on_second(get_object_pose(obj), Pose(Point3D(p.x, y, 0.1)))\n\n"
        "objs = get_objects()\n"
        "by = {o.color: o for o in objs}\n"
        f"{task}\n"
    )
    return "Here is the skill and the task code.\n\n```python\n" + code + "```\n"


def halves(gap):  # the right placement: half of each width plus the gap
    return f"    y = p.y + get_object_size(ref)[1] / 2 + {gap} + get_object_size(obj)[1] / 2\n"


T1 = 'place_next_to(by["red"], by["blue"])'
T2 = 'place_next_to(by["green"], by["red"])'
T3 = 'place_next_to(by["blue"], by["green"])'
steps = [
    {"match": "Task: put the red block right of the blue block", "content": answer(halves(0.05), "a 5 cm gap", T1)},
    {"match": "The user's correction: leave only a 1 cm gap", "content": answer(halves("gap"), "1 cm by default", T1)},
    {"match": "Task: put the green block right of the red block",
     "content": answer("    y = p.y + 0.05 + gap\n", "a fixed 5 cm width", T2)},
    {"match": "Hint from the user: use get_object_size for both widths", "content": answer(halves("gap"), "both widths", T2)},
    {"match": "Task: put the blue block right of the green block", "content": answer(halves("gap"), "both widths", T3)},
    {"match": "The user's correction: make the gap 3 cm", "content": answer(halves(0.03), "a 3 cm gap", T3)},
    {"match": "The user's correction: measure from the centres",
     "content": answer("    y = p.y + get_object_size(ref)[1] / 2 + gap\n", "from the centre of obj", T3)},
    {"match": "The user's correction: keep the half widths", "content": answer(halves("gap"), "half widths and the gap", T3)},
]
json.dump({"steps": steps}, open(sys.argv[1], "w"), indent=1)
