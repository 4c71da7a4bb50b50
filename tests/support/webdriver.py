"""A small W3C WebDriver client for skl's browser tests (standard library only).

Starts Debian's chromedriver on a free loopback port, opens headless Chromium (WebGL through
SwiftShader, so three.js draws without a GPU) and drives it: navigate, find by CSS selector,
click, type, read text and attributes, run a script, wait for a condition, take a screenshot.

    with Browser() as b:
        b.get(url)
        b.wait_css("#skills")
        b.click("#nav-sessions")
"""

import base64
import json
import os
import shutil
import socket
import subprocess
import tempfile
import time
import urllib.error
import urllib.request

ELEMENT = "element-6066-11e4-a52e-4f735466cecf"


class WebDriverError(Exception):
    pass


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Browser:
    def __init__(self, width=1400, height=1000, log=None):
        self.port = free_port()
        self.profile = tempfile.mkdtemp(prefix="skl-chromium-")
        driver = shutil.which("chromedriver") or "/usr/bin/chromedriver"
        self.proc = subprocess.Popen([driver, "--port=%d" % self.port, "--allowed-ips=127.0.0.1"],
                                     stdout=log or subprocess.DEVNULL, stderr=subprocess.STDOUT)
        self.base = "http://127.0.0.1:%d" % self.port
        for _ in range(200):
            try:
                self._call("GET", "/status")
                break
            except (urllib.error.URLError, ConnectionError, WebDriverError):
                time.sleep(0.05)
        else:
            raise WebDriverError("chromedriver did not start")
        args = ["--headless=new", "--no-sandbox", "--disable-gpu-sandbox", "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist", "--disable-dev-shm-usage",
                "--no-first-run", "--window-size=%d,%d" % (width, height), "--user-data-dir=" + self.profile]
        caps = {"capabilities": {"alwaysMatch": {"browserName": "chrome", "goog:chromeOptions": {
            "binary": shutil.which("chromium") or "/usr/bin/chromium", "args": args}}}}
        self.session = self._call("POST", "/session", caps)["sessionId"]

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.quit()

    def quit(self):
        try:
            self._call("DELETE", "/session/" + self.session)
        except Exception:
            pass
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        shutil.rmtree(self.profile, ignore_errors=True)

    # ---- the protocol ----
    def _call(self, method, path, body=None):
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.base + path, data=data, method=method,
                                     headers={"Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=120) as r:
                return json.loads(r.read() or b"{}").get("value")
        except urllib.error.HTTPError as e:
            try:
                v = json.loads(e.read()).get("value", {})
            except ValueError:
                v = {}
            raise WebDriverError("%s %s: %s: %s" % (method, path, v.get("error"), v.get("message", "")[:400]))

    def _s(self, path, body=None, method=None):
        return self._call(method or ("POST" if body is not None else "GET"), "/session/" + self.session + path, body)

    # ---- what tests use ----
    def get(self, url):
        self._s("/url", {"url": url})

    def find(self, css):
        """The elements matching `css` now (possibly none)."""
        found = self._s("/elements", {"using": "css selector", "value": css})
        return [f[ELEMENT] for f in found]

    def one(self, css):
        found = self.find(css)
        if not found:
            raise WebDriverError("nothing matches " + css)
        return found[0]

    def click(self, css):
        self._s("/element/%s/click" % self.one(css), {})

    def type(self, css, text, clear=True):
        e = self.one(css)
        if clear:
            self._s("/element/%s/clear" % e, {})
        self._s("/element/%s/value" % e, {"text": text})

    def text(self, css):
        return self._s("/element/%s/text" % self.one(css))

    def attr(self, css, name):
        return self._s("/element/%s/attribute/%s" % (self.one(css), name))

    def script(self, js, *args):
        return self._s("/execute/sync", {"script": js, "args": list(args)})

    def wait(self, what, cond, timeout=120, every=0.2):
        """Polls cond() until it returns something true, which it returns."""
        end = time.time() + timeout
        last = None
        while time.time() < end:
            try:
                v = cond()
                if v:
                    return v
            except WebDriverError as e:
                last = e
            time.sleep(every)
        raise WebDriverError("timed out waiting for " + what + (" (%s)" % last if last else ""))

    def wait_css(self, css, timeout=120):
        return self.wait(css, lambda: self.find(css), timeout)

    def wait_text(self, css, needle, timeout=120):
        return self.wait("'%s' in %s" % (needle, css), lambda: needle in self.script(
            "const e = document.querySelector(arguments[0]); return e ? e.textContent : '';", css), timeout)

    def screenshot(self, path):
        png = base64.b64decode(self._s("/screenshot"))
        os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
        with open(path, "wb") as f:
            f.write(png)
