#!/usr/bin/python3
"""skl's simulator against MuJoCo and Bullet on the same tabletop pick-and-place (bench/sim/README.md).

Builds the bench programs (mujoco_bench, bullet_bench, skl_bench: whichever the build defines),
runs every engine on the pick and tower tasks for each object count, interleaved (for each
repeat, for each N, for each task, each engine in turn) so that other load on the machine falls
on all engines alike, and prints per task the medians of wall time, real-time factor, place error
and tower drift; then skl's time against MuJoCo's and Bullet's, skl's N=30/N=5 scaling, and
whether skl meets its targets. Timings are printed, never asserted; a failed run is exit 1.

  bench/sim/run.py                         # 5 repeats, N = 5, 10, 30
  bench/sim/run.py --smoke                 # 1 repeat, N = 5: a quick check that it works
  bench/sim/run.py --build-dir /work/build-bench --jobs 1 --json
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
# Table order. skl: its product path (the arm, sleeping); skl_tool: skl's simulator on the peers'
# workload with every cube awake (the same work as MuJoCo 2.2.2); the peers.
ENGINES = ["skl", "skl_tool", "mujoco", "bullet"]
TASKS = ["pick", "tower"]
# Targets for skl (issue 14): time relative to MuJoCo doing the same work (skl_tool) at N=5 and
# N=30, skl's own scaling, drift.
MAX_VS_MUJOCO = 1.0
MAX_SCALING = 1.5
MAX_DRIFT_MM = 0.2


def target_name(engine):
    return engine + "_bench"


def defined_targets(build_dir):
    """Names of the targets the build system defines (cmake --build BUILD --target help)."""
    r = subprocess.run(["cmake", "--build", build_dir, "--target", "help"], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("error: %s is not a configured build directory (cmake -S %s -B %s -G Ninja): %s"
                 % (build_dir, ROOT, build_dir, r.stderr.strip()))
    names = set()
    for line in r.stdout.splitlines():
        m = re.match(r"^(?:\.\.\. )?([A-Za-z0-9_.+-]+)(?::|\s|$)", line.strip())
        if m:
            names.add(m.group(1))
    return names


def build(args):
    """Builds the bench targets that exist; returns the engines that can run."""
    targets = defined_targets(args.build_dir)
    engines = [e for e in ENGINES if target_name(e) in targets]
    for e in ENGINES:
        if e not in engines:
            print("note: target %s is not defined in %s; %s is left out" % (target_name(e), args.build_dir, e),
                  file=sys.stderr)
    if not engines:
        sys.exit("error: no bench target is defined (are MuJoCo and Bullet installed?)")
    if not args.no_build:
        cmd = ["cmake", "--build", args.build_dir, "--target"] + [target_name(e) for e in engines]
        if args.jobs:
            cmd += ["--parallel", str(args.jobs)]
        print("building: %s" % " ".join(cmd), file=sys.stderr)
        r = subprocess.run(cmd, stdout=sys.stderr)
        if r.returncode != 0:
            sys.exit("error: the build failed (%d)" % r.returncode)
    return engines


def binary(args, engine):
    return os.path.join(args.build_dir, "bench", "sim", target_name(engine))


def run_one(args, engine, task, n, repeat):
    cmd = [binary(args, engine), "--task", task, "--objects", str(n), "--repeats", "1"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    rows = []
    for line in r.stdout.splitlines():
        line = line.strip()
        if line.startswith("{"):
            try:
                rows.append(json.loads(line))
            except ValueError:
                pass
    if r.returncode != 0 or len(rows) != 1 or not rows[0].get("ok", True):
        msg = r.stderr.strip().splitlines()[-1] if r.stderr.strip() else "exit status %d" % r.returncode
        return {"engine": engine, "task": task, "objects": n, "repeat": repeat, "ok": False, "error": msg}
    row = rows[0]
    row["repeat"] = repeat
    row.setdefault("ok", True)
    return row


def median(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def summarise(runs, engines, tasks, objects):
    """Medians per (task, engine, N); drift also as its maximum."""
    summary = []
    for task in tasks:
        for engine in engines:
            for n in objects:
                rs = [r for r in runs if (r["task"], r["engine"], r["objects"]) == (task, engine, n)]
                good = [r for r in rs if r["ok"]]
                summary.append({
                    "task": task, "engine": engine, "objects": n, "runs": len(rs), "ok": len(good),
                    "wall_ms": median([r["wall_ms"] for r in good]),
                    "rtf": median([r["rtf"] for r in good]),
                    "sim_s": median([r["sim_s"] for r in good]),
                    "place_err_mm": median([r["place_err_mm"] for r in good]),
                    "drift_mm": median([r["drift_mm"] for r in good]),
                    "drift_max_mm": max([r["drift_mm"] for r in good], default=None),
                    "build_ms": median([r["build_ms"] for r in good]),
                })
    return summary


def lookup(summary, task, engine, n, key="wall_ms"):
    for s in summary:
        if (s["task"], s["engine"], s["objects"]) == (task, engine, n):
            return s[key]
    return None


def ratio(a, b):
    return a / b if a is not None and b not in (None, 0) else None


def compare(summary, engines, tasks, objects):
    ratios = []
    for task in tasks:
        for n in objects:
            skl = lookup(summary, task, "skl", n)
            same = lookup(summary, task, "skl_tool", n)
            ratios.append({"task": task, "objects": n,
                           "skl_over_mujoco": ratio(skl, lookup(summary, task, "mujoco", n)),
                           "skl_over_bullet": ratio(skl, lookup(summary, task, "bullet", n)),
                           "skl_tool_over_mujoco": ratio(same, lookup(summary, task, "mujoco", n)),
                           "skl_tool_over_bullet": ratio(same, lookup(summary, task, "bullet", n))})
    scaling = {t: ratio(lookup(summary, t, "skl", 30), lookup(summary, t, "skl", 5)) for t in tasks}

    def verdict(value, limit):
        return None if value is None else value <= limit

    pick = lambda n: next((r["skl_tool_over_mujoco"] for r in ratios if (r["task"], r["objects"]) == ("pick", n)), None)
    drifts = [s["drift_max_mm"] for s in summary if s["task"] == "tower" and s["engine"] == "skl"
              and s["drift_max_mm"] is not None]
    targets = {
        "skl_vs_mujoco_n5": {"value": pick(5), "limit": MAX_VS_MUJOCO, "met": verdict(pick(5), MAX_VS_MUJOCO)},
        "skl_vs_mujoco_n30": {"value": pick(30), "limit": MAX_VS_MUJOCO, "met": verdict(pick(30), MAX_VS_MUJOCO)},
        "skl_n30_over_n5": {"value": scaling.get("pick"), "limit": MAX_SCALING,
                            "met": verdict(scaling.get("pick"), MAX_SCALING)},
        "skl_tower_drift_mm": {"value": max(drifts) if drifts else None, "limit": MAX_DRIFT_MM,
                               "met": verdict(max(drifts) if drifts else None, MAX_DRIFT_MM)},
    }
    return ratios, scaling, targets


def fmt(v, spec="%.1f"):
    return "-" if v is None else spec % v


def print_report(summary, ratios, scaling, targets, engines, tasks, objects, info):
    print("bench/sim: %s repeat(s), median of each; load average %.2f before, %.2f after"
          % (info["repeats"], info["load_before"], info["load_after"]))
    for task in tasks:
        print("\n%s task%s" % (task, " (three cubes stacked on B, then 2 s standing)" if task == "tower" else ""))
        print("  %-9s %4s  %10s  %8s  %8s  %13s  %9s  %5s" % ("engine", "N", "wall ms", "RTF", "sim s",
                                                           "place err mm", "drift mm", "ok"))
        for engine in engines:
            for n in objects:
                s = next(x for x in summary if (x["task"], x["engine"], x["objects"]) == (task, engine, n))
                drift = fmt(s["drift_mm"], "%.4f") if task == "tower" else "-"
                print("  %-9s %4d  %10s  %8s  %8s  %13s  %9s  %5s" % (
                    engine, n, fmt(s["wall_ms"]), fmt(s["rtf"]), fmt(s["sim_s"], "%.3f"),
                    fmt(s["place_err_mm"], "%.4f"), drift, "%d/%d" % (s["ok"], s["runs"])))
    if "skl" not in engines:
        print("\nskl_bench is missing: no ratios or targets for skl.")
        return
    print("\nthe same work: skl_tool (every cube awake, the peers' box tool) over each peer (median wall time)")
    for r in ratios:
        print("  %-5s N=%-3d  skl_tool/MuJoCo %6s   skl_tool/Bullet %6s" % (r["task"], r["objects"],
                                                                          fmt(r["skl_tool_over_mujoco"], "%.2f"),
                                                                          fmt(r["skl_tool_over_bullet"], "%.2f")))
    print("\ndifferent work, not a result: skl's product path (the arm's links colliding, sleeping) over each peer")
    for r in ratios:
        print("  %-5s N=%-3d  skl/MuJoCo %6s   skl/Bullet %6s" % (r["task"], r["objects"],
                                                                fmt(r["skl_over_mujoco"], "%.2f"),
                                                                fmt(r["skl_over_bullet"], "%.2f")))
    for task in tasks:
        print("  %-5s skl N=30 / N=5: %s" % (task, fmt(scaling.get(task), "%.2f")))
    print("\ntargets")
    names = {"skl_vs_mujoco_n5": "skl_tool <= %.1fx MuJoCo, pick N=5" % MAX_VS_MUJOCO,
             "skl_vs_mujoco_n30": "skl_tool <= %.1fx MuJoCo, pick N=30" % MAX_VS_MUJOCO,
             "skl_n30_over_n5": "skl pick N=30 / N=5 <= %.1f" % MAX_SCALING,
             "skl_tower_drift_mm": "skl tower drift <= %.1f mm (worst run)" % MAX_DRIFT_MM}
    for key, t in targets.items():
        state = "not measured" if t["met"] is None else ("met" if t["met"] else "NOT met")
        print("  %-40s %8s  %s" % (names[key], fmt(t["value"], "%.3f"), state))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build-dir", default=os.environ.get("SKL_BUILD_DIR", os.path.join(ROOT, "build")),
                    help="a configured build directory (default: $SKL_BUILD_DIR or ./build in the repository)")
    ap.add_argument("--repeats", type=int, default=5, help="runs per engine, task and N (default 5)")
    ap.add_argument("--objects", default="5,10,30", help="comma-separated object counts (default 5,10,30)")
    ap.add_argument("--tasks", default="pick,tower", help="comma-separated tasks (default pick,tower)")
    ap.add_argument("--smoke", action="store_true", help="1 repeat, N=5 only: a quick check that it works")
    ap.add_argument("--json", action="store_true", help="print the raw and summarised results as JSON")
    ap.add_argument("--jobs", type=int, help="parallel build jobs (default: the build tool's)")
    ap.add_argument("--no-build", action="store_true", help="run what is built, do not build")
    args = ap.parse_args()
    try:
        objects = [int(x) for x in args.objects.split(",") if x.strip()]
    except ValueError:
        ap.error("--objects takes comma-separated integers")
    tasks = [t.strip() for t in args.tasks.split(",") if t.strip()]
    if any(t not in TASKS for t in tasks) or not tasks:
        ap.error("--tasks takes pick and/or tower")
    if args.smoke:
        args.repeats, objects = 1, [5]
    if args.repeats < 1 or not objects or any(n < 3 or n > 40 for n in objects):
        ap.error("--repeats must be at least 1 and every N in 3..40")
    args.build_dir = os.path.abspath(args.build_dir)

    engines = build(args)
    info = {"repeats": args.repeats, "objects": objects, "tasks": tasks, "engines": engines,
            "build_dir": args.build_dir, "load_before": os.getloadavg()[0]}
    runs = []
    total = args.repeats * len(objects) * len(tasks) * len(engines)
    for repeat in range(args.repeats):
        for n in objects:
            for task in tasks:
                for engine in engines:
                    r = run_one(args, engine, task, n, repeat)
                    runs.append(r)
                    print("[%d/%d] %-6s %-5s N=%-3d %s" % (
                        len(runs), total, engine, task, n,
                        "%.1f ms" % r["wall_ms"] if r["ok"] else "FAILED: " + r["error"]), file=sys.stderr)
    info["load_after"] = os.getloadavg()[0]
    summary = summarise(runs, engines, tasks, objects)
    ratios, scaling, targets = compare(summary, engines, tasks, objects)
    if args.json:
        json.dump({"info": info, "runs": runs, "summary": summary, "ratios": ratios,
                   "skl_n30_over_n5": scaling, "targets": targets if "skl" in engines else None},
                  sys.stdout, indent=1, sort_keys=True)
        print()
    else:
        print_report(summary, ratios, scaling, targets, engines, tasks, objects, info)
    failed = [r for r in runs if not r["ok"]]
    for r in failed:
        print("failed: %s %s N=%d repeat %d: %s" % (r["engine"], r["task"], r["objects"], r["repeat"], r["error"]),
              file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
