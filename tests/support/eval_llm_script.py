#!/usr/bin/python3
"""The scripted model of skl eval's tests: a script for tests/support/llm_server.py that answers
each case of a suite with its reference solution on some seeds and with a wrong one (or worse) on
others, by a fixed plan, and the exact result that plan must give.

    eval_llm_script.py SUITE_DIR SOLUTIONS_DIR SCRIPT_OUT EXPECTED_OUT

SOLUTIONS_DIR holds reference/<case>.py and wrong/<case>.py. The plan, over the cases in id order:
every 5th case (the 1st, 6th, ...) gets the wrong solution on every seed; every 5th from the 2nd,
the reference on its first seed and the wrong one after it; the 3rd case code that raises; the 4th
an answer without code (and so does the re-ask); all others the reference on every seed. Requests
are told apart by their last user message, which ends with "Task: <instruction>" (the actor
prompt); the attempts of a case come in seed order (skl eval asks one at a time, in case and seed
order). EXPECTED_OUT is {"cases": {id: {"passed": k, "attempts": n, "outcomes": {...}}},
"passed": K, "attempts": N}.
"""
import json
import os
import sys


def fenced(code):
    return "```python\n" + code.rstrip("\n") + "\n```\n"


def main():
    suite, sols, script_out, expected_out = sys.argv[1:5]
    cases = []
    for name in sorted(os.listdir(suite)):
        if name.endswith(".json"):
            with open(os.path.join(suite, name)) as f:
                cases.append(json.load(f))
    cases.sort(key=lambda c: c["id"])
    instructions = [c["instruction"] for c in cases]
    for a in instructions:
        for b in instructions:
            if a != b and ("Task: " + b).startswith("Task: " + a):
                sys.exit("instruction %r is a prefix of %r: the script could not tell them apart" % (a, b))
    steps, expected = [], {}
    total_pass = total = 0
    for i, c in enumerate(cases):
        n = len(c["seeds"])
        ref = open(os.path.join(sols, "reference", c["id"] + ".py")).read()
        wrong = open(os.path.join(sols, "wrong", c["id"] + ".py")).read()
        match = "Task: " + c["instruction"]
        if i == 2:
            answers, outcomes = [fenced("raise ValueError('the scripted model gives up')")] * n, {"exception": n}
        elif i == 3:
            answers, outcomes = ["I would rather not write code for this."] * n, {"no-code": n}
        elif i % 5 == 0:
            answers, outcomes = [fenced(wrong)] * n, {"check-failed": n}
        elif i % 5 == 1:
            answers = [fenced(ref)] + [fenced(wrong)] * (n - 1)
            outcomes = {"pass": 1}
            if n > 1:
                outcomes["check-failed"] = n - 1
        else:
            answers, outcomes = [fenced(ref)] * n, {"pass": n}
        for a in answers:
            steps.append({"match": match, "content": a})
        passed = outcomes.get("pass", 0)
        expected[c["id"]] = {"passed": passed, "attempts": n, "outcomes": outcomes}
        total_pass += passed
        total += n
    # The re-ask of an answer without code (its last user message names the problem, not the task).
    script = {"steps": steps, "default": {"content": "Still no code, sorry."}}
    with open(script_out, "w") as f:
        json.dump(script, f, indent=1)
    with open(expected_out, "w") as f:
        json.dump({"cases": expected, "passed": total_pass, "attempts": total}, f, indent=1, sort_keys=True)
        f.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
