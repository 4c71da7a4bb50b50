#!/usr/bin/python3
"""skl test on a generated library of 50 tasks (issue 6): the cold run and the warm (cached) run,
beside the ideal of the same run, the sum of the individual rollout times divided by the jobs.

    /usr/bin/python3 bench/test/test_bench.py [--build-dir build] [--tasks 50] [--jobs N] [--runs 3]

Builds the library once per run in a temp directory with `skl task add` (skills place_at,
place_next_to, stack_on and line_up, tasks on seeded scenes), then, per round: `skl test --no-cache
--json` (cold: every rollout runs) and `skl test --json` (warm: every result cached). Times are
wall-clock times of the whole skl process; the rollout times come from the cold run's own JSON
(each trial's wall_ms in its sandboxed child). Prints the medians and the ratios. Asserts nothing.
"""

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

SKILLS = {
    "place_at": '''def place_at(obj, x, y):
    """Put obj down with its centre at (x, y) on the table."""
    put_first_on_second(get_object_pose(obj), Pose(Point3D(x, y, 0.1)))
''',
    "place_next_to": '''def place_next_to(obj, ref, gap=0.01):
    """Put obj on the right of ref (larger y), `gap` metres between them."""
    p = get_object_pose(ref).position
    place_at(obj, p.x, p.y + get_object_size(ref)[1] / 2 + gap + get_object_size(obj)[1] / 2)
''',
    "stack_on": '''def stack_on(top, bottom):
    """Put top on bottom."""
    put_first_on_second(get_object_pose(top), get_object_pose(bottom))
''',
    "line_up": '''def line_up(objs):
    """Put objs in a row from left to right, starting where the first one is."""
    for prev, obj in zip(objs, objs[1:]):
        place_next_to(obj, prev)
''',
}
SCENE = "1 red block, 1 blue block, 1 green block"


def task_code(i):
    """Task i of the library: one of the four skills with arguments that vary with i."""
    head = "objs = get_objects()\nby = {o.color: o for o in objs}\n"
    kind = i % 4
    if kind == 0:
        return "place_at", head + f"place_at(by['red'], {0.40 + 0.01 * (i % 20):.2f}, {-0.25 + 0.02 * (i % 10):.2f})\n"
    if kind == 1:
        return "place_next_to", head + f"place_next_to(by['green'], by['blue'], gap={0.005 + 0.001 * (i % 10):.3f})\n"
    if kind == 2:
        return "stack_on", head + "stack_on(by['red'], by['blue'])\n"
    return "line_up", head + "line_up([by['blue'], by['red'], by['green']])\n"


def sh(skl, args, cwd, check=True):
    p = subprocess.run([skl] + args, cwd=cwd, capture_output=True, text=True)
    if check and p.returncode != 0:
        sys.exit(f"skl {' '.join(args)} failed ({p.returncode}):\n{p.stderr}")
    return p


def build_library(skl, root, n):
    repo = os.path.join(root, "lib")
    sh(skl, ["init", repo], root)
    for name, src in SKILLS.items():
        header = src.split('"""')[0] + '"""' + src.split('"""')[1] + '"""\n'
        for fname, text in (("h.py", header), ("s.py", src)):
            with open(os.path.join(root, fname), "w") as f:
                f.write(text)
        sh(skl, ["propose", name, "--header", os.path.join(root, "h.py")], repo)
        sh(skl, ["edit", name, "--file", os.path.join(root, "s.py")], repo)
    t0 = time.monotonic()
    for i in range(n):
        skill, code = task_code(i)
        path = os.path.join(root, "t.py")
        with open(path, "w") as f:
            f.write(code)
        sh(skl, ["task", "add", skill, "--instruction", f"task {i}", "--scene", SCENE, "--seed", str(i), "--code", path], repo)
        if sys.stderr.isatty():
            print(f"\rbuilding the library: {i + 1}/{n} tasks", end="", file=sys.stderr, flush=True)
    print(f"\rbuilt {n} tasks in {time.monotonic() - t0:.1f} s" + " " * 20, file=sys.stderr)
    return repo


def timed_test(skl, repo, args, env=None):
    t0 = time.monotonic()
    p = subprocess.run([skl, "test", "--json"] + args, cwd=repo, capture_output=True, text=True,
                       env=dict(os.environ, **(env or {})))
    wall = time.monotonic() - t0
    if p.returncode not in (0, 1):
        sys.exit(f"skl test failed ({p.returncode}):\n{p.stderr}")
    return wall, json.loads(p.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build-dir", default=os.environ.get("SKL_BUILD_DIR", "build"))
    ap.add_argument("--skl", help="the skl binary (default: BUILD/cli/skl)")
    ap.add_argument("--tasks", type=int, default=50)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--runs", type=int, default=3)
    a = ap.parse_args()
    skl = os.path.abspath(a.skl or os.path.join(a.build_dir, "cli", "skl"))
    if not os.access(skl, os.X_OK):
        sys.exit(f"no skl binary at {skl}: build first (cmake --build {a.build_dir})")
    root = tempfile.mkdtemp(prefix="skl-test-bench.")
    try:
        repo = build_library(skl, root, a.tasks)
        cold, warm, ideal, start, own, own_ideal, own_start = [], [], [], [], [], [], []
        for r in range(a.runs):
            # The default: the persistent runtime (left running by the `skl task add`s above).
            wall, d = timed_test(skl, repo, ["--no-cache", "--jobs", str(a.jobs)])
            assert d["rollouts"] == a.tasks and d["cached"] == 0, "the cold run must run every rollout"
            cold.append(wall)
            start.append(d["runtime_start_ms"] / 1000)
            ideal.append(sum(t["rollout_ms"] for t in d["tasks"]) / 1000 / d["jobs"])
            # The same with a runtime of its own, as the first skl command after the persistent
            # runtime idled out (or with SKL_RUNTIME_DAEMON=0) pays for it.
            wall_o, do = timed_test(skl, repo, ["--no-cache", "--jobs", str(a.jobs)], {"SKL_RUNTIME_DAEMON": "0"})
            assert do["rollouts"] == a.tasks, "the cold run must run every rollout"
            own.append(wall_o)
            own_start.append(do["runtime_start_ms"] / 1000)
            own_ideal.append(sum(t["rollout_ms"] for t in do["tasks"]) / 1000 / do["jobs"])
            wall_w, dw = timed_test(skl, repo, ["--jobs", str(a.jobs)])
            assert dw["rollouts"] == 0 and dw["cached"] == a.tasks, "the warm run must answer from the cache"
            warm.append(wall_w)
            print(f"round {r + 1}: cold {wall:.2f} s, ideal {ideal[-1]:.2f} s, own runtime {wall_o:.2f} s "
                  f"(ideal {own_ideal[-1]:.2f} s), warm {wall_w:.3f} s; "
                  f"{d['summary']['passed']} passed", file=sys.stderr)
        c, i, w, s = statistics.median(cold), statistics.median(ideal), statistics.median(warm), statistics.median(start)
        print(f"skl test, {a.tasks} tasks, {a.jobs} jobs, median of {a.runs} rounds")
        print(f"  cold run (every rollout):           {c:7.2f} s")
        print(f"  sum of rollouts / jobs (same run):  {i:7.2f} s")
        print(f"  cold / ideal:                       {c / i:7.2f}   (target <= 1.15)")
        print(f"  of the cold run, connecting to the persistent runtime: {s:5.3f} s")
        o, oi, os_ = statistics.median(own), statistics.median(own_ideal), statistics.median(own_start)
        print(f"  cold run, runtime of its own (SKL_RUNTIME_DAEMON=0): {o:5.2f} s = {o / oi:.2f} x its ideal "
              f"{oi:.2f} s; of it, starting skl-runtime: {os_:.2f} s")
        print(f"  warm run (every result cached):     {w:7.3f} s   (target <= 1 s)")
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
