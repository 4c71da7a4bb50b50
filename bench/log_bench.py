#!/usr/bin/python3
"""skl log against git log on one generated repository, in one run (SPEC §10, issue 2).

Builds (once, cached) a skl repository of N events with bench/gen_repo.py, rebuilds its index
once (timed), then times, best of R runs with a warm cache and output to /dev/null:

  skl log --oneline             vs  git log --oneline
  skl log SKILL --oneline       vs  git log --oneline -- skills/SKILL.py

and prints each pair with the ratio skl/git (issue 2's target: at most 0.5). It also checks that
both print the same commits in the same order with the same subjects; a disagreement is exit 1.
Timings are printed, never asserted.

  bench/log_bench.py                   # 100,000 events, best of 5
  bench/log_bench.py --smoke           # 2,000 events, one run, plus skl fsck: seconds
"""

import argparse
import hashlib
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
TARGET = 0.5


def env():
    e = dict(os.environ, NO_COLOR="1", GIT_CONFIG_NOSYSTEM="1", GIT_CONFIG_GLOBAL="/dev/null")
    e.pop("GIT_DIR", None)
    e.pop("GIT_WORK_TREE", None)
    return e


def cached_repo(args):
    """The generated repository for these arguments, generated when not cached yet."""
    with open(os.path.join(HERE, "gen_repo.py"), "rb") as f:
        gen_hash = hashlib.sha1(f.read()).hexdigest()[:10]
    key = "repo-e%d-s%d-k%d-%s" % (args.events, args.seed, args.skills, gen_hash)
    base = os.path.join(args.build_dir, "bench")
    path = os.path.join(base, key)
    if not os.path.exists(os.path.join(path, "manifest.json")):
        os.makedirs(base, exist_ok=True)
        tmp = tempfile.mkdtemp(prefix=key + ".tmp-", dir=base)
        os.rmdir(tmp)
        print("generating %d events into %s (once; cached)..." % (args.events, path), file=sys.stderr)
        subprocess.run([sys.executable, os.path.join(HERE, "gen_repo.py"), "--events", str(args.events),
                        "--seed", str(args.seed), "--skills", str(args.skills), "--out", tmp], check=True)
        shutil.rmtree(path, ignore_errors=True)
        os.rename(tmp, path)  # a killed generation never looks cached
    with open(os.path.join(path, "manifest.json")) as f:
        return os.path.join(path, "repo"), json.load(f)


def timed(cmd, cwd):
    t = time.perf_counter()
    r = subprocess.run(cmd, cwd=cwd, env=env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    elapsed = time.perf_counter() - t
    if r.returncode != 0:
        sys.exit("error: '%s' exited %d: %s" % (" ".join(cmd), r.returncode, r.stderr.decode(errors="replace")))
    return elapsed


def output(cmd, cwd):
    return subprocess.run(cmd, cwd=cwd, env=env(), capture_output=True, check=True, text=True).stdout


def compare(skl, repo, skl_args, git_args, what):
    """Same commits, same order, same subjects: full ids from --json, the timed --oneline by prefix."""
    problems = []
    rows = json.loads(output([skl, "log"] + skl_args + ["--json"], repo))
    git_lines = output(["git", "log", "--format=%H %s"] + git_args, repo).splitlines()
    git_rows = [l.split(" ", 1) for l in git_lines]
    skl_full = [(r["commit"], r["subject"]) for r in rows]
    git_full = [(h, s) for h, s in git_rows]
    if skl_full != git_full:
        first = next((i for i, (a, b) in enumerate(zip(skl_full, git_full)) if a != b), min(len(skl_full), len(git_full)))
        problems.append("%s: skl --json and git differ at row %d (%d vs %d rows)" % (what, first, len(skl_full),
                                                                                    len(git_full)))
    oneline = output([skl, "log"] + skl_args + ["--oneline"], repo).splitlines()
    if len(oneline) != len(git_full):
        problems.append("%s: skl --oneline printed %d lines, git %d" % (what, len(oneline), len(git_full)))
    for i, (line, (h, s)) in enumerate(zip(oneline, git_full)):
        short, _, rest = line.partition(" ")
        if rest.startswith("(HEAD -> "):  # skl decorates the tip; git does not when piped
            rest = rest.split(") ", 1)[1] if ") " in rest else ""
        if not h.startswith(short) or len(short) < 7 or rest != s:
            problems.append("%s: --oneline row %d is '%s', git has %s %s" % (what, i, line, h, s))
            break
    return len(git_full), problems


def machine():
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return "%s, %d cores, %s" % (cpu, os.cpu_count() or 0, platform.platform())


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--events", type=int, default=100000)
    ap.add_argument("--seed", type=int, default=20260101)
    ap.add_argument("--skills", type=int, default=200)
    ap.add_argument("--runs", type=int, default=5, help="best of this many runs (default 5)")
    ap.add_argument("--build-dir", default=os.environ.get("SKL_BUILD_DIR", os.path.join(ROOT, "build")),
                    help="build directory: skl is BUILD/cli/skl, the repository is cached under BUILD/bench")
    ap.add_argument("--skl", help="the skl binary (default: BUILD/cli/skl)")
    ap.add_argument("--skill", help="the skill for 'skl log SKILL' (default: a typical one from the manifest)")
    ap.add_argument("--fsck", action="store_true", help="also run skl fsck on the repository")
    ap.add_argument("--smoke", action="store_true", help="2,000 events, one run, fsck: a quick check that it works")
    args = ap.parse_args()
    if args.smoke:
        args.events, args.runs, args.fsck = 2000, 1, True
    args.build_dir = os.path.abspath(args.build_dir)
    skl = os.path.abspath(args.skl or os.path.join(args.build_dir, "cli", "skl"))
    if not os.access(skl, os.X_OK):
        sys.exit("error: no skl binary at %s\nhint: build it, or pass --skl PATH / --build-dir DIR" % skl)

    repo, manifest = cached_repo(args)
    skill = args.skill or manifest["typical_skill"]["name"]
    git_version = output(["git", "--version"], repo).strip()
    print("skl log benchmark, %s" % time.strftime("%Y-%m-%d %H:%M %Z"))
    print("machine: %s" % machine())
    print("repository: %s (%d events, seed %d, tip %s)" % (repo, manifest["events"], manifest["seed"],
                                                          manifest["tip"][:12]))
    print("skl: %s; %s; best of %d, warm cache, output to /dev/null" % (skl, git_version, args.runs))

    if args.fsck:
        t = time.perf_counter()
        r = subprocess.run([skl, "fsck"], cwd=repo, env=env(), capture_output=True, text=True)
        print("%-60s %8.3f s  (%s)" % ("skl fsck", time.perf_counter() - t,
                                       "ok" if r.returncode == 0 else "FAILED: " + r.stdout + r.stderr))
        if r.returncode != 0:
            return 1
    rebuild = timed([skl, "index", "rebuild"], repo)
    print("%-60s %8.3f s" % ("skl index rebuild", rebuild))

    pairs = [
        (["log", "--oneline"], ["log", "--oneline"], "skl log --oneline", "git log --oneline"),
        (["log", skill, "--oneline"], ["log", "--oneline", "--", "skills/%s.py" % skill],
         "skl log %s --oneline" % skill, "git log --oneline -- skills/%s.py" % skill),
    ]
    cmds = []
    for s_args, g_args, _, _ in pairs:
        cmds += [[skl] + s_args, ["git"] + g_args]
    for c in cmds:  # warm the page cache and the index
        timed(c, repo)
    best = [float("inf")] * len(cmds)
    for _ in range(args.runs):
        for i, c in enumerate(cmds):  # interleaved, so load from other work hits both alike
            best[i] = min(best[i], timed(c, repo))
    for k, (_, _, s_name, g_name) in enumerate(pairs):
        s_t, g_t = best[2 * k], best[2 * k + 1]
        ratio = s_t / g_t
        if manifest["events"] >= 100000:
            verdict = "target <= %.1f: %s" % (TARGET, "met" if ratio <= TARGET else "MISSED")
        else:  # process start dominates small repositories; issue 2's target is for 100,000 events
            verdict = "target applies at 100,000 events"
        print("%-60s %8.3f s" % (s_name, s_t))
        print("%-60s %8.3f s   skl/git %.3f  (%s)" % (g_name, g_t, ratio, verdict))

    n_all, p1 = compare(skl, repo, [], [], "log")
    n_skill, p2 = compare(skl, repo, [skill], ["--", "skills/%s.py" % skill], "log " + skill)
    for p in p1 + p2:
        print("DISAGREE: " + p)
    if p1 or p2:
        return 1
    print("outputs agree: %d commits on main, %d for %s (ids, order and subjects)" % (n_all, n_skill, skill))
    return 0


if __name__ == "__main__":
    sys.exit(main())
