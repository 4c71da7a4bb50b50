#!/usr/bin/python3
"""bench/web: page loads in headless Chromium (README.md).

    page_load.py REPO [--runs N] [--build-dir BUILD]

Starts `web_bench REPO --hold`, which serves REPO with skl's workbench and, beside it, a civetweb
server answering the same requests with the bytes skl answered (recorded, no engine work). Each
page (library, the session with the most turns, history) is loaded N times in each, from a blank
tab: the time from navigation to the view drawn with its data (the page's own mark,
document.body.dataset.drawnMs, from performance.now()). Prints the median and the worst.
"""

import argparse
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "tests", "support"))
from webdriver import Browser  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("repo")
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--build-dir", default=os.environ.get("SKL_BUILD_DIR", "build"))
    a = ap.parse_args()
    bench = os.path.join(a.build_dir, "cli", "web_bench")
    p = subprocess.Popen([bench, a.repo, "--hold"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    urls = {}
    for _ in range(2):
        name, url = p.stdout.readline().split()
        urls[name] = url
    session = subprocess.run(["git", "-C", a.repo, "for-each-ref", "--format=%(refname:lstrip=3)", "refs/skl/sessions/"],
                             capture_output=True, text=True, check=True).stdout.split()
    # The session with the most turns, as web_bench chose it: its turn commits on the ref.
    counts = {s: int(subprocess.run(["git", "-C", a.repo, "rev-list", "--count", "refs/skl/sessions/" + s],
                                    capture_output=True, text=True).stdout or 0) for s in session}
    sid = max(counts, key=counts.get)
    pages = [("library", "#/library", "library"), ("session", "#/session/" + sid, "session"), ("history", "#/history", "history")]
    base = {"skl": urls["skl"].split("?")[0], "civetweb": urls["civetweb"]}
    results = {}
    try:
        with Browser() as b:
            b.get(urls["skl"])  # the token becomes the cookie
            b.wait_css("#skills")
            for server in ("skl", "civetweb"):
                for name, hash_, view in pages:
                    t = []
                    for _ in range(a.runs + 1):
                        b.get("about:blank")
                        b.get(base[server] + hash_)
                        ms = b.wait(name, lambda: b.script(
                            "return document.body.dataset.view === arguments[0] ? Number(document.body.dataset.drawnMs) : 0;", view))
                        t.append(ms)
                    results[(server, name)] = t[1:]  # the first warms the browser's process
    finally:
        p.stdin.close()
        p.wait(30)
    print("page loads in headless Chromium, navigation to the view drawn with its data; ms over %d loads" % a.runs)
    print("%-8s %10s %8s %12s %8s" % ("page", "skl p50", "max", "civetweb p50", "max"))
    for name, _, _ in pages:
        s, c = results[("skl", name)], results[("civetweb", name)]
        print("%-8s %10.0f %8.0f %12.0f %8.0f" % (name, statistics.median(s), max(s), statistics.median(c), max(c)))
    p50 = max(statistics.median(results[("skl", n)]) for n, _, _ in pages)
    worst = max(max(results[("skl", n)]) for n, _, _ in pages)
    peer_worst = max(max(results[("civetweb", n)]) for n, _, _ in pages)
    print("target 200 ms: the slowest page's median %.0f ms (%s); the worst single load %.0f ms, the peer's %.0f ms"
          % (p50, "met" if p50 <= 200 else "NOT met", worst, peer_worst))


if __name__ == "__main__":
    main()
