#!/usr/bin/python3
"""skl's simulator against MuJoCo and Bullet doing the same work (bench/sim/README.md).

Two workloads, every engine in one run, interleaved (for each repeat, for each case, each engine
in turn) so that other load on the machine falls on all engines alike:

  arm   skl's product path (its arm's seven links and the held cube push the scene) recorded by
        skl_bench and replayed in MuJoCo and Bullet: the same arm, the same motion, the same cubes.
        Two treatments: "same" (each engine's own sleeping: skl's, Bullet's deactivation, none in
        MuJoCo 2.2.2) and "awake" (no engine sleeps: full dynamics). Cases: pick at N = 5, 10, 30,
        tower (3 cubes, N = 5), stack10 (10 cubes).
  tool  workload.h's box tool driven by its own segment driver, every cube awake, in skl's
        contact model (skl_tool), MuJoCo and Bullet: the peers' original workload.

Prints per case and engine the medians of wall time, ms per pick-and-place, body-seconds
integrated and wall microseconds per body-second, how far each peer left the cubes from where skl
left them, drift; the ratios skl/peer; and whether skl meets issue 14's targets. Timings are
printed, never asserted; a failed run is exit 1.

  bench/sim/run.py                         # 5 repeats, both workloads
  bench/sim/run.py --smoke                 # 1 repeat, pick N=5 only
  bench/sim/run.py --build-dir /work/build-bench --no-build --repeats 3 --json
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
PEERS = ["mujoco", "bullet"]
TARGETS_BY_ENGINE = {"skl": "skl_bench", "skl_tool": "skl_tool_bench", "mujoco": "mujoco_bench",
                     "bullet": "bullet_bench"}
ARM_CASES = [("pick", 5), ("pick", 10), ("pick", 30), ("tower", 5), ("stack10", 10)]
TOOL_CASES = [("pick", 5), ("pick", 10), ("pick", 30), ("tower", 5)]
TREATMENTS = ["same", "awake"]
PLACEMENTS = {"pick": 1, "tower": 3, "stack10": 10}
RUN_TIMEOUT_S = 900  # one bench process; a hung engine is a failed run, not a hung benchmark
# Failures measured and explained in docs/PERFORMANCE.md ("Outcomes"): reported as expected, and
# not the exit status; one that passes is reported too.
EXPECTED_FAILURES = {
    ("arm", "mujoco", "stack10", 10, "awake"):
        "MuJoCo's welded cube 3 pops 8 mm sideways at its release on skl's awake stack10 recording",
}
# Issue 14's targets for skl (arm workload, "same" treatment: each engine's sleeping).
MAX_VS_MUJOCO = 1.0
MAX_SCALING = 1.5
MAX_STACK10_MS = 2000.0
MAX_DRIFT_MM = 0.2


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
    engines = [e for e, t in TARGETS_BY_ENGINE.items() if t in targets]
    for e, t in TARGETS_BY_ENGINE.items():
        if e not in engines:
            print("note: target %s is not defined in %s; %s is left out" % (t, args.build_dir, e), file=sys.stderr)
    if "skl" not in engines:
        sys.exit("error: skl_bench is not defined: nothing to compare")
    if not args.no_build:
        cmd = ["cmake", "--build", args.build_dir, "--target"] + [TARGETS_BY_ENGINE[e] for e in engines]
        if args.jobs:
            cmd += ["--parallel", str(args.jobs)]
        print("building: %s" % " ".join(cmd), file=sys.stderr)
        r = subprocess.run(cmd, stdout=sys.stderr)
        if r.returncode != 0:
            sys.exit("error: the build failed (%d)" % r.returncode)
    for e in list(engines):
        if not os.access(binary(args, e), os.X_OK):
            print("note: %s is defined but not built (%s); %s is left out" % (TARGETS_BY_ENGINE[e], binary(args, e), e),
                  file=sys.stderr)
            engines.remove(e)
    if "skl" not in engines:
        sys.exit("error: skl_bench is not built: nothing to compare")
    return engines


def binary(args, engine):
    return os.path.join(args.build_dir, "bench", "sim", TARGETS_BY_ENGINE[engine])


def run_cmd(cmd, key):
    """Runs one bench program; returns its one JSON row with key's fields, ok False on failure."""
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    except (OSError, subprocess.TimeoutExpired) as e:
        return dict(key, ok=False, error="%s: %s" % (os.path.basename(cmd[0]), e))
    rows = []
    for line in r.stdout.splitlines():
        if line.strip().startswith("{"):
            try:
                rows.append(json.loads(line))
            except ValueError:
                pass
    row = rows[0] if len(rows) == 1 else {}
    row.update(key)
    if r.returncode != 0 or len(rows) != 1 or not row.get("ok", True):
        row["ok"] = False
        row["error"] = r.stderr.strip().splitlines()[-1] if r.stderr.strip() else "exit status %d" % r.returncode
    row.setdefault("ok", True)
    return row


def arm_runs(args, engines, cases, repeat, tmp):
    """One repeat of the arm workload: for each case and treatment skl records, the peers replay."""
    out = []
    for task, n in cases:
        for treatment in TREATMENTS:
            rec = os.path.join(tmp, "%s-%d-%s.rec" % (task, n, treatment))
            awake = ["--awake"] if treatment == "awake" else []
            key = {"workload": "arm", "task": task, "objects": n, "treatment": treatment, "repeat": repeat}
            skl = run_cmd([binary(args, "skl"), "--task", task, "--objects", str(n), "--record", rec] + awake,
                          dict(key, engine="skl"))
            out.append(skl)
            for peer in [e for e in PEERS if e in engines]:
                if skl["ok"]:
                    out.append(run_cmd([binary(args, peer), "--replay", rec] + awake, dict(key, engine=peer)))
                else:
                    out.append(dict(key, engine=peer, ok=False, error="skl's run failed: nothing to replay"))
    return out


def tool_runs(args, engines, cases, repeat):
    out = []
    for task, n in cases:
        for engine in [e for e in ["skl_tool"] + PEERS if e in engines]:
            # Treatment "tool": skl_tool and MuJoCo integrate every cube, Bullet sleeps as in its defaults.
            key = {"workload": "tool", "task": task, "objects": n, "treatment": "tool", "repeat": repeat,
                   "engine": engine}
            row = run_cmd([binary(args, engine), "--task", task, "--objects", str(n), "--repeats", "1"], key)
            if row["ok"]:
                row["ms_per_pick"] = row["wall_ms"] / PLACEMENTS[task]
            out.append(row)
    return out


def median(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


FIELDS = ["wall_ms", "ms_per_pick", "placing_ms", "sim_s", "body_s", "us_per_body_s", "final_dev_mm",
          "place_err_mm", "drift_mm"]


def summarise(runs):
    """Medians per (workload, task, N, treatment, engine); drift also as its maximum."""
    groups = {}
    for r in runs:
        groups.setdefault((r["workload"], r["task"], r["objects"], r["treatment"], r["engine"]), []).append(r)
    summary = []
    for (workload, task, n, treatment, engine), rs in groups.items():
        good = [r for r in rs if r["ok"]]
        s = {"workload": workload, "task": task, "objects": n, "treatment": treatment, "engine": engine,
             "runs": len(rs), "ok": len(good),
             "drift_max_mm": max([r.get("drift_mm", 0) for r in good], default=None)}
        for f in FIELDS:
            s[f] = median([r.get(f) for r in good])
        summary.append(s)
    return summary


def lookup(summary, workload, task, n, treatment, engine, key="wall_ms"):
    for s in summary:
        if (s["workload"], s["task"], s["objects"], s["treatment"], s["engine"]) == (workload, task, n, treatment,
                                                                                       engine):
            return s[key]
    return None


def ratio(a, b):
    return a / b if a is not None and b not in (None, 0) else None


def compare(summary, arm_cases, tool_cases):
    ratios = []
    for task, n in arm_cases:
        for treatment in TREATMENTS:
            skl = lookup(summary, "arm", task, n, treatment, "skl")
            ratios.append({"workload": "arm", "task": task, "objects": n, "treatment": treatment,
                           "over_mujoco": ratio(skl, lookup(summary, "arm", task, n, treatment, "mujoco")),
                           "over_bullet": ratio(skl, lookup(summary, "arm", task, n, treatment, "bullet"))})
    for task, n in tool_cases:
        skl = lookup(summary, "tool", task, n, "tool", "skl_tool")
        ratios.append({"workload": "tool", "task": task, "objects": n, "treatment": "tool",
                       "over_mujoco": ratio(skl, lookup(summary, "tool", task, n, "tool", "mujoco")),
                       "over_bullet": ratio(skl, lookup(summary, "tool", task, n, "tool", "bullet"))})

    def pick(n):
        return next((r["over_mujoco"] for r in ratios
                     if (r["workload"], r["task"], r["objects"], r["treatment"]) == ("arm", "pick", n, "same")), None)

    def verdict(value, limit):
        return None if value is None else value <= limit

    def all_ok(task, n):
        """Every skl run of the case succeeded (a failed run must not drop out of a target)."""
        s = [x for x in summary if (x["workload"], x["task"], x["objects"], x["treatment"], x["engine"]) ==
             ("arm", task, n, "same", "skl")]
        return bool(s) and s[0]["ok"] == s[0]["runs"]

    scaling = ratio(lookup(summary, "arm", "pick", 30, "same", "skl"), lookup(summary, "arm", "pick", 5, "same", "skl"))
    stack = lookup(summary, "arm", "stack10", 10, "same", "skl", "placing_ms") if all_ok("stack10", 10) else None
    # The stands are awake in skl in both treatments (World::simulate_for); the "same" runs are judged.
    drifts = [s["drift_max_mm"] for s in summary if s["workload"] == "arm" and s["task"] in ("tower", "stack10")
              and s["treatment"] == "same" and s["engine"] == "skl" and s["drift_max_mm"] is not None]
    drift = max(drifts) if drifts and all_ok("tower", 5) and all_ok("stack10", 10) else None
    targets = {
        "pick_n5_vs_mujoco": {"value": pick(5), "limit": MAX_VS_MUJOCO, "met": verdict(pick(5), MAX_VS_MUJOCO)},
        "pick_n30_vs_mujoco": {"value": pick(30), "limit": MAX_VS_MUJOCO, "met": verdict(pick(30), MAX_VS_MUJOCO)},
        "pick_n30_over_n5": {"value": scaling, "limit": MAX_SCALING, "met": verdict(scaling, MAX_SCALING)},
        "stack10_ms": {"value": stack, "limit": MAX_STACK10_MS, "met": verdict(stack, MAX_STACK10_MS)},
        "stack_drift_mm": {"value": drift, "limit": MAX_DRIFT_MM, "met": verdict(drift, MAX_DRIFT_MM)},
    }
    return ratios, targets


def fmt(v, spec="%.1f"):
    return "-" if v is None else spec % v


def print_report(summary, ratios, targets, arm_cases, tool_cases, engines, info):
    print("bench/sim: %s repeat(s), median of each; load average %.2f before, %.2f after"
          % (info["repeats"], info["load_before"], info["load_after"]))
    header = "  %-8s %-6s %9s %9s %9s %7s %9s %10s %9s %9s %6s" % (
        "engine", "treat.", "wall ms", "ms/pick", "placing", "sim s", "body-s", "us/body-s", "dev mm",
        "drift mm", "ok")

    def row(s):
        return "  %-8s %-6s %9s %9s %9s %7s %9s %10s %9s %9s %6s" % (
            s["engine"], s["treatment"], fmt(s["wall_ms"]), fmt(s["ms_per_pick"]), fmt(s["placing_ms"]),
            fmt(s["sim_s"], "%.2f"), fmt(s["body_s"], "%.2f"), fmt(s["us_per_body_s"], "%.0f"),
            fmt(s["final_dev_mm"], "%.3f"), fmt(s["drift_mm"], "%.4f"), "%d/%d" % (s["ok"], s["runs"]))

    if arm_cases:
        print("\narm workload: skl's arm (7 links + held cube pushing the scene), recorded by skl, replayed by"
              " the peers")
        for task, n in arm_cases:
            print("\n%s, N=%d" % (task, n))
            print(header)
            for treatment in TREATMENTS:
                for engine in ["skl"] + PEERS:
                    s = [x for x in summary if (x["workload"], x["task"], x["objects"], x["treatment"],
                                                x["engine"]) == ("arm", task, n, treatment, engine)]
                    if s:
                        print(row(s[0]))
    if tool_cases:
        print("\ntool workload: workload.h's 3 cm box tool and segment driver; skl_tool and MuJoCo integrate every"
              " cube, Bullet sleeps (its defaults)")
        for task, n in tool_cases:
            print("\n%s, N=%d" % (task, n))
            print(header)
            for engine in ["skl_tool"] + PEERS:
                s = [x for x in summary if (x["workload"], x["task"], x["objects"], x["engine"]) ==
                     ("tool", task, n, engine)]
                if s:
                    print(row(s[0]))
    print("\nskl over each peer doing the same work (median wall time)")
    for r in ratios:
        print("  %-4s %-7s N=%-3d %-6s  skl/MuJoCo %6s   skl/Bullet %6s" % (
            r["workload"], r["task"], r["objects"], r["treatment"], fmt(r["over_mujoco"], "%.2f"),
            fmt(r["over_bullet"], "%.2f")))
    print("\ntargets (issue 14; arm workload, each engine's sleeping)")
    names = {"pick_n5_vs_mujoco": "pick N=5: skl <= %.1fx MuJoCo" % MAX_VS_MUJOCO,
             "pick_n30_vs_mujoco": "pick N=30: skl <= %.1fx MuJoCo" % MAX_VS_MUJOCO,
             "pick_n30_over_n5": "skl pick N=30 / N=5 <= %.1f" % MAX_SCALING,
             "stack10_ms": "skl stack10 build <= %.0f ms" % MAX_STACK10_MS,
             "stack_drift_mm": "skl tower/stack drift <= %.1f mm (worst run)" % MAX_DRIFT_MM}
    for key, t in targets.items():
        state = "not measured" if t["met"] is None else ("met" if t["met"] else "NOT met")
        print("  %-44s %9s  %s" % (names[key], fmt(t["value"], "%.3f"), state))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build-dir", default=os.environ.get("SKL_BUILD_DIR", os.path.join(ROOT, "build")),
                    help="a configured build directory (default: $SKL_BUILD_DIR or ./build in the repository)")
    ap.add_argument("--repeats", type=int, default=5, help="runs per engine and case (default 5)")
    ap.add_argument("--workloads", default="arm,tool", help="arm and/or tool (default both)")
    ap.add_argument("--smoke", action="store_true",
                    help="1 repeat, arm pick N=5 only (whatever --workloads says): a quick check that it works")
    ap.add_argument("--json", action="store_true", help="print the raw and summarised results as JSON")
    ap.add_argument("--jobs", type=int, help="parallel build jobs (default: the build tool's)")
    ap.add_argument("--no-build", action="store_true", help="run what is built, do not build")
    args = ap.parse_args()
    workloads = [w.strip() for w in args.workloads.split(",") if w.strip()]
    if not workloads or any(w not in ("arm", "tool") for w in workloads):
        ap.error("--workloads takes arm and/or tool")
    if args.repeats < 1:
        ap.error("--repeats must be at least 1")
    arm_cases = ARM_CASES if "arm" in workloads else []
    tool_cases = TOOL_CASES if "tool" in workloads else []
    if args.smoke:
        args.repeats, arm_cases, tool_cases = 1, [("pick", 5)], []
    args.build_dir = os.path.abspath(args.build_dir)

    engines = build(args)
    if "skl_tool" not in engines:
        tool_cases = []
    info = {"repeats": args.repeats, "arm_cases": arm_cases, "tool_cases": tool_cases, "engines": engines,
            "build_dir": args.build_dir, "load_before": os.getloadavg()[0]}
    runs = []
    with tempfile.TemporaryDirectory(prefix="skl-bench-sim-") as tmp:
        for repeat in range(args.repeats):
            new = arm_runs(args, engines, arm_cases, repeat, tmp) + tool_runs(args, engines, tool_cases, repeat)
            for r in new:
                print("[repeat %d] %-4s %-8s %-7s N=%-3d %-6s %s" % (
                    repeat, r["workload"], r["engine"], r["task"], r["objects"], r["treatment"],
                    "%.1f ms" % r["wall_ms"] if r["ok"] else "FAILED: " + r["error"]), file=sys.stderr)
            runs += new
    info["load_after"] = os.getloadavg()[0]
    summary = summarise(runs)
    ratios, targets = compare(summary, arm_cases, tool_cases)
    if args.json:
        json.dump({"info": info, "runs": runs, "summary": summary, "ratios": ratios, "targets": targets},
                  sys.stdout, indent=1, sort_keys=True)
        print()
    else:
        print_report(summary, ratios, targets, arm_cases, tool_cases, engines, info)
    def case(r):
        return (r["workload"], r["engine"], r["task"], r["objects"], r["treatment"])

    failed = [r for r in runs if not r["ok"]]
    for r in failed:
        expected = EXPECTED_FAILURES.get(case(r))
        print("%s: %s %s %s N=%d %s repeat %d: %s" % ("expected failure" if expected else "failed", r["workload"],
                                                      r["engine"], r["task"], r["objects"], r["treatment"],
                                                      r["repeat"], r["error"]), file=sys.stderr)
    for r in runs:
        if r["ok"] and case(r) in EXPECTED_FAILURES:
            print("note: expected to fail but passed: %s %s %s N=%d %s repeat %d (update EXPECTED_FAILURES and "
                  "docs/PERFORMANCE.md)" % (case(r) + (r["repeat"],)), file=sys.stderr)
    return 1 if any(case(r) not in EXPECTED_FAILURES for r in failed) else 0


if __name__ == "__main__":
    sys.exit(main())
