"""Scripted LLM answers for the teaching tests: the place_next_to skill and its task code in one
fenced block, as the skill-learning prompt asks (standard library only).

    answer(task, gap=0.01, mark="", spin=False, prose=True)

`task` is the task code's last line (e.g. 'place_next_to(by["red"], by["blue"])'); `mark` a comment
line in the skill that tells attempts apart in diffs; `spin`: the skill loops for ever on a scene
of two objects (a rollout that only its time limit or a cancel ends)."""


def answer(task, gap=0.01, mark="", spin=False, prose=True):
    lines = ["def place_next_to(obj, ref, gap=%s):" % gap,
             '    """Put obj on the right of ref (larger y), leaving `gap` metres between them."""']
    if mark:
        lines.append("    # " + mark)
    if spin:
        lines += ["    while len(get_objects()) == 2:", "        pass"]
    lines += ["    p = get_object_pose(ref).position",
              "    y = p.y + get_object_size(ref)[1] / 2 + gap + get_object_size(obj)[1] / 2",
              "    put_first_on_second(get_object_pose(obj), Pose(Point3D(p.x, y, 0.1)))",
              "", "objs = get_objects()", "by = {o.color: o for o in objs}", task]
    return ("Here is the code.\n\n" if prose else "") + "```python\n" + "\n".join(lines) + "\n```\n"
