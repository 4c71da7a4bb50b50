#!/usr/bin/python3
"""A whole teaching session in headless Chromium, through the workbench's page only.

    teach_in_browser.py URL REPO [SHOTS_DIR]

The page must be served by `skl serve` for REPO, whose LLM settings point at the scripted server
of tests/e2e/test_serve_teach.sh. Every step is a click or a keystroke in the page; what is
asserted is what the page then shows and what the repository then holds (git, through subprocess).
Prints one line per step; exits non-zero with the reason at the first failure.
"""

import os
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from webdriver import Browser, WebDriverError  # noqa: E402

URL, REPO = sys.argv[1], sys.argv[2]
SHOTS = sys.argv[3] if len(sys.argv) > 3 else ""


def git(*args):
    return subprocess.run(["git", "-C", REPO] + list(args), check=True, capture_output=True, text=True).stdout.strip()


def step(msg):
    print("--", msg, flush=True)


def check(cond, msg):
    if not cond:
        raise SystemExit("FAIL: " + msg)


def shot(b, name):
    if SHOTS:
        b.screenshot(os.path.join(SHOTS, name + ".png"))


def turn_shown(b, n):
    """Waits until the session page shows turn n as recorded (its actions are back)."""
    b.wait("turn %d drawn" % n, lambda: b.script(
        "const a = document.getElementById('account');"
        "return a && a.dataset.turn === String(arguments[0]) && document.getElementById('actions') !== null"
        " && !document.getElementById('prior-running');", n))


def frames(b):
    return b.wait("the 3D playback", lambda: int(b.attr("#viewer", "data-frames") or 0))


def new_session(b, task, scene, seed=None):
    """Starts a session from the Teaching page's form and waits for its first turn."""
    b.click("#nav-sessions")
    b.wait_css("#new-start")
    b.type("#new-task", task)
    b.type("#new-scene", scene)
    if seed is not None:
        b.type("#new-seed", str(seed))
    b.click("#new-start")
    turn_shown(b, 1)


def timeline(b):
    return b.script("return [...document.querySelectorAll('#timeline button')].map(x => x.textContent);")


def main(b):
    head0 = git("rev-parse", "HEAD")
    step("open the printed URL: the token becomes a cookie")
    b.get(URL)
    b.wait_css("#skills")
    check("token=" not in b.script("return location.href;"), "the token stays in the address bar")

    step("start a session from the form")
    new_session(b, "put the red block right of the blue block", "1 red block, 1 blue block", seed=1)
    check(frames(b) > 10, "the first turn plays back in 3D")
    check("moved red block" in b.text("#account"), "the account says what moved: " + b.text("#account"))
    session = b.script("return location.hash.split('/')[2];")
    check(session.startswith("s-"), "the address names the session: " + session)
    check(git("rev-parse", "refs/skl/sessions/" + session) != "", "the session's ref exists")
    shot(b, "teach-turn")

    step("type a correction: a new turn with its playback and its diff")
    b.type("#say", "leave only a 1 cm gap")
    b.click("#do-correct")
    turn_shown(b, 2)
    frames(b)
    diff = b.text("#turn-diff")
    check("-    # first" in diff and "+    # fixed" in diff, "the diff against turn 1: " + diff)
    check(timeline(b) == ["1 generate", "2 correct"], "the timeline: %s" % timeline(b))

    step("a slow hint, cancelled: nothing is recorded")
    ref_before = git("rev-parse", "refs/skl/sessions/" + session)
    b.type("#say", "slow please")
    b.click("#do-hint")
    b.wait("the job panel", lambda: b.script("const j = document.getElementById('job'); return j && !j.hidden;"))
    b.click("#cancel")
    b.wait_text("#action-result", "interrupted")
    check(git("rev-parse", "refs/skl/sessions/" + session) == ref_before, "a cancelled turn changes nothing")

    step("step back: click turn 1 on the timeline, continue from it")
    b.click("#timeline button[data-turn='1']")
    b.wait("turn 1 shown", lambda: b.attr("#account", "data-turn") == "1")
    b.click("#do-back")
    turn_shown(b, 3)
    check(timeline(b)[-1] == "3 back", "the timeline: %s" % timeline(b))

    step("correct again, then accept: the gate's results and the commit")
    b.type("#say", "leave only a 1 cm gap")
    b.click("#do-correct")
    turn_shown(b, 4)
    b.click("#do-accept")
    b.wait_css("#accepted")
    accepted = b.text("#accepted")
    check("accept place_next_to" in accepted, "the accept says what it recorded: " + accepted)
    head1 = git("rev-parse", "HEAD")
    check(head1 != head0, "accept moved the branch")
    check(head1[:10] in accepted, "the page names the commit %s: %s" % (head1[:10], accepted))
    b.click("#to-history")
    b.wait_text("#commits", "accept place_next_to: put the red block right of the blue block")
    check(head1[:10] in b.text("#commits"), "History lists the accept's commit")
    shot(b, "teach-history")

    step("a second task whose first attempt breaks the first: accept refused, naming it")
    new_session(b, "put the green block right of the red block", "1 red block, 1 blue block, 1 green block")
    b.click("#do-accept")
    b.wait_css("#refused")
    refused = b.text("#action-result")
    check("1 earlier task fails" in refused, "the refusal counts the failing task: " + refused)
    check("put the red block right of the blue block" in refused, "the refusal names the task: " + refused)
    check(git("rev-parse", "HEAD") == head1, "a refused accept changes nothing")
    shot(b, "teach-refused")

    step("edit the code in the page: the edited attempt is rolled out as a turn; then rerun it")
    b.click("#do-edit-open")
    b.wait("the editor", lambda: b.script("return !document.getElementById('editor').hidden;"))
    src = b.script("return document.getElementById('edit-skill').value;")
    check("gap=0.03" in src, "the editor holds the current attempt: " + src[:200])
    b.type("#edit-skill", src.replace("gap=0.03", "gap=0.01").replace("# breaks-task-1", "# edited in the page"))
    b.type("#say", "one centimetre, by hand")
    b.click("#do-edit")
    turn_shown(b, 2)
    check(timeline(b)[-1] == "2 edit", "the timeline: %s" % timeline(b))
    check("+    # edited in the page" in b.text("#turn-diff"), "the edit's diff: " + b.text("#turn-diff"))
    check("PASS" in b.text("#prior"), "the edited attempt passes the earlier task: " + b.text("#prior"))
    b.click("#do-rerun")
    turn_shown(b, 3)
    check(timeline(b)[-1] == "3 rollout", "the timeline: %s" % timeline(b))

    step("retry with two candidates, side by side; pick the second")
    b.type("#retry-n", "2")
    b.click("#do-retry")
    turn_shown(b, 4)
    b.wait("two candidate viewers", lambda: len(b.find("#candidates .candidate")) == 2)
    b.wait("both played back", lambda: len(b.find("#candidates .viewer[data-frames]")) == 2)
    b.script("document.getElementById('candidates').scrollIntoView();")
    shot(b, "teach-candidates")
    b.click("#pick-2")
    turn_shown(b, 5)
    check(timeline(b)[-1] == "5 pick", "the timeline: %s" % timeline(b))

    step("accept: now every earlier task passes")
    b.click("#do-accept")
    b.wait_css("#accepted")
    tip = git("log", "-1", "--format=%s")
    check(tip == "accept place_next_to: put the green block right of the red block", "the second accept is the branch's tip: " + tip)
    check("cand-2" in git("show", "HEAD:skills/place_next_to.py"), "the picked candidate is what was accepted")

    step("a third task, accepted past the earlier tasks it breaks (forced, recorded)")
    new_session(b, "put the blue block right of the green block", "1 red block, 1 blue block, 1 green block")
    b.click("#force")
    b.click("#do-accept")
    b.wait_css("#accepted")
    check("forced past" in b.text("#accepted"), "the forced accept says so: " + b.text("#accepted"))
    check("Forced-By" in git("log", "-1", "--format=%B") or "forced" in git("log", "-1", "--format=%B").lower(),
          "the commit records the force: " + git("log", "-1", "--format=%B"))

    step("Tests: every task, two jittered trials, live; the failing ones with pictures and diagnostics")
    b.click("#nav-tests")
    b.wait_css("#test-run")
    b.type("#test-trials", "2")
    b.type("#test-jitter-mm", "1")
    b.click("#test-run")
    b.wait_text("#test-summary", "passed")
    summary = b.text("#test-summary")
    rows = b.find("#test-results tr[data-task]")
    check(len(rows) == 3, "three tasks in the results: %d (%s)" % (len(rows), summary))
    check("failed" in summary and not summary.startswith("3 passed"), "the summary counts the failures: " + summary)
    failing = b.script("return [...document.querySelectorAll('#test-results tr.failing')].map(r => r.dataset.task);")
    check(len(failing) >= 1, "a failing task is marked: " + summary)
    b.wait("the failing tasks' pictures", lambda: b.script(
        "const imgs = [...document.querySelectorAll('#test-results tr.failing img')];"
        "return imgs.length >= 2 && imgs.every(i => i.complete && i.naturalWidth > 0);"))
    diag = b.text("#test-results tr.failing")
    check("from its expected place" in diag and "trial seed" in diag, "the diagnostics of a failing task: " + diag)
    shot(b, "tests")

    step("Skill: the behavioural diff of the last two versions")
    b.get(URL.split("?")[0] + "#/skill/place_next_to")
    b.wait_css("#do-behaviour")
    b.click("#do-behaviour")
    b.wait_css("#behaviour-table")
    changed = b.script("return [...document.querySelectorAll('#behaviour-table tr.changed')].map(r => r.textContent);")
    check(any("PASS" in c and "FAIL" in c for c in changed), "a task changes from PASS to FAIL: %s" % changed)
    shot(b, "behaviour")

    step("a fourth session, abandoned from the page")
    new_session(b, "put the red block right of the green block", "1 red block, 1 green block")
    tip = git("rev-parse", "HEAD")
    b.type("#say", "not today")
    b.click("#do-abandon")
    b.wait_text("#session-status", "abandoned")
    check(git("rev-parse", "HEAD") == tip, "abandoning leaves the branch as it was")

    step("History: the commit graph and the branches")
    b.click("#nav-history")
    b.wait_css("#branches")
    check("main" in b.text("#branches"), "the branches list main: " + b.text("#branches"))
    graph = b.script("return [...document.querySelectorAll('#commits td.graph')].map(t => t.textContent).join('|');")
    check("*" in graph and "|\\" in graph, "the graph draws commits and the merges' lanes: " + graph[:400])
    step("ok")


with Browser() as browser:
    try:
        main(browser)
    except (WebDriverError, SystemExit) as e:
        # What the page showed when it failed, for the test's log.
        try:
            print("page at failure:", browser.script("return location.hash + '\\n' + document.body.innerText.slice(0, 3000);"))
            if SHOTS or os.environ.get("SKL_FAILURE_SHOT"):
                browser.screenshot(os.environ.get("SKL_FAILURE_SHOT") or os.path.join(SHOTS, "failure.png"))
        except Exception:
            pass
        raise
