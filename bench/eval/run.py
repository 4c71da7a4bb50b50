#!/usr/bin/python3
"""bench/eval: skl's own time for a whole suite at one seed (issue 16's target: <= 60 s on 2 cores).

    /usr/bin/python3 bench/eval/run.py [--build-dir build] [--repeats 3] [--seeds 1] [--jobs N] [--json]

Runs `skl eval tabletop-1 --no-library --replay tests/eval/tabletop-1/cassette.jsonl --seeds K`
REPEATS times (the LLM answered from the recorded cassette, so its time is near zero and what is
measured is skl's: loading the suite, rendering the prompts, parsing the answers in skl-runtime,
the rollouts and the judging) and prints the medians of skl's own time (the result's skl_ms: wall
less the LLM's latency) and of the wall time, the sum of the rollouts' own times and its ideal
over the jobs, and the slowest rollouts. Timings are never asserted; rounds whose per-case passes
differ from each other are reported and are exit 1.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=0)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    skl = os.path.join(a.build_dir, "cli", "skl")
    cassette = os.path.join(ROOT, "tests", "eval", "tabletop-1", "cassette.jsonl")
    cmd = [skl, "eval", "tabletop-1", "--no-library", "--replay", cassette, "--seeds", str(a.seeds), "--json"]
    if a.jobs:
        cmd += ["--jobs", str(a.jobs)]
    rounds = []
    with tempfile.TemporaryDirectory() as cwd:  # outside any repository: primitives only
        for _ in range(a.repeats):
            p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
            if p.returncode != 0:
                sys.stderr.write(p.stderr)
                return 1
            rounds.append(json.loads(p.stdout))
    last = rounds[-1]
    rollouts = sorted(((r["rollout_ms"], c["id"], r["seed"]) for c in last["cases"] for r in c["results"]), reverse=True)
    jobs = a.jobs or os.cpu_count()
    fig = {
        "cases": len(last["cases"]),
        "attempts": last["summary"]["attempts"],
        "passed": last["summary"]["passed"],
        "skl_s": statistics.median(r["summary"]["skl_ms"] for r in rounds) / 1000,
        "wall_s": statistics.median(r["summary"]["wall_ms"] for r in rounds) / 1000,
        "llm_s": statistics.median(r["summary"]["llm_ms"] for r in rounds) / 1000,
        "rollouts_sum_s": sum(x[0] for x in rollouts) / 1000,
        "jobs": jobs,
        "slowest": [{"case": c, "seed": s, "s": ms / 1000} for ms, c, s in rollouts[:5]],
        "load": os.getloadavg()[0],
    }
    same = len({json.dumps([(c["id"], c["passed"]) for c in r["cases"]]) for r in rounds}) == 1
    if a.json:
        print(json.dumps(fig, indent=1))
    else:
        print("bench/eval: tabletop-1, %d cases, %d attempts at %d seed(s), %d repeats, medians; load %.2f"
              % (fig["cases"], fig["attempts"], a.seeds, a.repeats, fig["load"]))
        print("  skl's own time (wall less the LLM's)  %7.1f s" % fig["skl_s"])
        print("  wall                                  %7.1f s   (LLM from the cassette: %.2f s)" % (fig["wall_s"], fig["llm_s"]))
        print("  rollouts, summed                      %7.1f s   (ideal over %d jobs: %.1f s)"
              % (fig["rollouts_sum_s"], jobs, fig["rollouts_sum_s"] / jobs))
        print("  passed                                %4d of %d" % (fig["passed"], fig["attempts"]))
        print("  slowest rollouts:")
        for x in fig["slowest"]:
            print("    %6.2f s  %s seed %d" % (x["s"], x["case"], x["seed"]))
        print("target (issue 16): skl's own time <= 60 s   %.1f  %s" % (fig["skl_s"], "met" if fig["skl_s"] <= 60 else "NOT met"))
    if not same:
        print("the rounds' results differ", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
