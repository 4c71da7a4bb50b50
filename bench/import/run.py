#!/usr/bin/python3
"""skl import cap-options and skl test over a cap_options memory of real size (bench/import/README.md).

Generates a memory with tests/support/make_cap_memory.py --scale (default 48 skills, 80 examples
of 5 to 30 objects: stacks up to 5 high, rows, two-level walls, zones), imports it, then runs
`skl test` cold (`--no-cache`) and warm (every result cached) REPEATS times, interleaved, and prints
the medians, the ideal of the cold run (the sum of its rollouts' own times divided by the jobs),
the slowest rollouts and issue 15's targets (cold <= 60 s, warm <= 1 s, no rollout over 10 s).
Timings are printed, never asserted; a run in which a task does not pass is exit 1.

  bench/import/run.py [--build-dir build] [--repeats 3] [--scale 48,80] [--jobs N] [--json]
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

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
GENERATOR = os.path.join(ROOT, "tests", "support", "make_cap_memory.py")
MAX_COLD_S, MAX_WARM_S, MAX_ROLLOUT_S = 60.0, 1.0, 10.0


def timed(cmd, cwd, env):
    t0 = time.monotonic()
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    return time.monotonic() - t0, r


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build-dir", default=os.environ.get("SKL_BUILD_DIR", os.path.join(ROOT, "build")))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--scale", default="48,80", help="SKILLS,EXAMPLES (default 48,80: the measured real memory)")
    ap.add_argument("--jobs", type=int, default=0, help="skl test -j (default: the number of cores)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    skl = os.path.join(os.path.abspath(args.build_dir), "cli", "skl")
    if not os.access(skl, os.X_OK):
        sys.exit("error: %s is not built (cmake --build %s)" % (skl, args.build_dir))
    env = dict(os.environ)
    tmp = tempfile.mkdtemp(prefix="skl-bench-import-")
    try:
        mem, lib = os.path.join(tmp, "memory"), os.path.join(tmp, "lib")
        subprocess.run(["/usr/bin/python3", GENERATOR, mem, "--scale", args.scale], check=True)
        import_s, r = timed([skl, "import", "cap-options", mem, lib, "--json"], tmp, env)
        if r.returncode != 0:
            sys.exit("error: the import failed: " + r.stderr.strip())
        report = json.loads(r.stdout)
        jobs = ["-j", str(args.jobs)] if args.jobs else []
        cold, warm, runs = [], [], []
        for _ in range(args.repeats):
            s, r = timed([skl, "test", "--no-cache", "--json"] + jobs, lib, env)
            run = json.loads(r.stdout)
            cold.append(s)
            runs.append(run)
            s, r2 = timed([skl, "test", "--json"] + jobs, lib, env)
            warm.append(s)
            if r.returncode != 0 or r2.returncode != 0:
                print("warning: skl test exited %d / %d" % (r.returncode, r2.returncode), file=sys.stderr)
        last = runs[-1]
        rollouts = sorted(((t["rollout_ms"] / 1000.0, t["skill"], t["instruction"]) for t in last["tasks"]), reverse=True)
        ideal = [sum(t["rollout_ms"] for t in run["tasks"]) / 1000.0 / max(1, run["jobs"]) for run in runs]
        failed = [t for run in runs for t in run["tasks"] if t["result"] != "PASS"]
        out = {
            "memory": {"skills": len(report["skills"]), "examples": report["examples"], "tasks": report["tasks"],
                       "commits": report["commits"]},
            "import_s": import_s,
            "cold_s": statistics.median(cold), "warm_s": statistics.median(warm), "ideal_s": statistics.median(ideal),
            "jobs": last["jobs"], "repeats": args.repeats,
            "slowest": [{"s": s, "skill": k, "instruction": i} for s, k, i in rollouts[:5]],
            "passed": last["summary"]["passed"], "total": last["summary"]["total"],
            "targets": {"cold_s": MAX_COLD_S, "warm_s": MAX_WARM_S, "rollout_s": MAX_ROLLOUT_S},
        }
        if args.json:
            print(json.dumps(out, indent=1, sort_keys=True))
        else:
            print("bench/import: %d skills, %d examples -> %d tasks in %d commits; %d repeats, medians; load %.2f"
                  % (out["memory"]["skills"], out["memory"]["examples"], out["memory"]["tasks"],
                     out["memory"]["commits"], args.repeats, os.getloadavg()[0]))
            print("  skl import cap-options           %8.2f s" % import_s)
            print("  skl test, cold (--no-cache)      %8.2f s   (ideal: rollouts / %d jobs %.2f s, ratio %.2f)"
                  % (out["cold_s"], out["jobs"], out["ideal_s"], out["cold_s"] / out["ideal_s"]))
            print("  skl test, warm (all cached)      %8.3f s" % out["warm_s"])
            print("  tasks passing                    %d of %d" % (out["passed"], out["total"]))
            print("  slowest rollouts:")
            for x in out["slowest"]:
                print("    %6.2f s  %s: %s" % (x["s"], x["skill"], x["instruction"]))
            print("targets (issue 15)")
            for name, value, limit in (("cold <= 60 s", out["cold_s"], MAX_COLD_S), ("warm <= 1 s", out["warm_s"], MAX_WARM_S),
                                       ("slowest rollout <= 10 s", rollouts[0][0], MAX_ROLLOUT_S)):
                print("  %-26s %8.2f  %s" % (name, value, "met" if value <= limit else "NOT met"))
        return 1 if failed else 0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
