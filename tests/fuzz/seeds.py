#!/usr/bin/python3
"""Writes the seed corpus of every fuzz target (tests/fuzz/README.md) into OUT/<target>/.

The seeds come from the project's own tests and fixtures, so the fuzzers start from inputs the
readers already accept: string literals of the unit tests of each reader, scene specs and JSON
heredocs of the end-to-end tests, the demo cassette (each line, its answers, the answers' text),
and the commit messages of this repository. The small hand-made seeds committed in
tests/fuzz/corpus/<target>/ are passed to libFuzzer separately (scripts/fuzz.sh).

usage: tests/fuzz/seeds.py SOURCE_DIR OUT_DIR
"""

import hashlib
import json
import os
import re
import subprocess
import sys

SRC, OUT = sys.argv[1], sys.argv[2]
MAX_SEED = 64 * 1024  # libFuzzer's inputs stay small; a larger fixture is not a useful seed

counts = {}


def seed(target, data):
    if isinstance(data, str):
        data = data.encode("utf-8", "surrogateescape")
    if not data or len(data) > MAX_SEED:
        return
    d = os.path.join(OUT, target)
    os.makedirs(d, exist_ok=True)
    name = hashlib.sha1(data).hexdigest()
    path = os.path.join(d, name)
    if not os.path.exists(path):
        with open(path, "wb") as f:
            f.write(data)
        counts[target] = counts.get(target, 0) + 1


def read(rel):
    try:
        with open(os.path.join(SRC, rel), encoding="utf-8", errors="surrogateescape") as f:
            return f.read()
    except FileNotFoundError:
        return ""


# C++ string literals: raw strings R"delim(...)delim" and ordinary "..." with escapes.
RAW = re.compile(r'R"([^(\s]{0,16})\((.*?)\)\1"', re.S)
PLAIN = re.compile(r'(?<![A-Za-z0-9_R])"((?:[^"\\\n]|\\.)*)"')
ESCAPES = {"n": "\n", "t": "\t", "r": "\r", "0": "\0", "\\": "\\", '"': '"', "'": "'"}


def unescape(s):
    return re.sub(r"\\(x[0-9a-fA-F]{2}|.)",
                  lambda m: chr(int(m.group(1)[1:], 16)) if m.group(1)[0] == "x" else ESCAPES.get(m.group(1), m.group(1)),
                  s)


def literals(rel):
    text = read(rel)
    out = [m.group(2) for m in RAW.finditer(text)]
    rest = RAW.sub("", text)
    out += [unescape(m.group(1)) for m in PLAIN.finditer(rest)]
    return [s for s in out if len(s) >= 2]


def is_json(s):
    try:
        json.loads(s)
        return True
    except ValueError:
        return False


# ---- records: scene, task, skl.json, skill records (unit tests of repo_format/) ----
for rel in ["tests/repo_format/records_test.cpp", "tests/repo_format/json_io_test.cpp", "tests/engine/index_test.cpp",
            "tests/engine/merge_test.cpp"]:
    for s in literals(rel):
        if not s.lstrip().startswith(("{", "[")):
            continue
        for t in ["scene", "task", "config", "skill_meta", "result"]:
            seed(t, s)

# JSON heredocs and quoted JSON in the end-to-end tests (scenes, tasks written by hand).
for name in sorted(os.listdir(os.path.join(SRC, "tests/e2e"))):
    text = read("tests/e2e/" + name)
    for m in re.finditer(r"<<'?(\w+)'?\n(.*?)\n\1\n", text, re.S):
        body = m.group(2)
        if body.lstrip().startswith("{"):
            for t in ["scene", "task", "config", "skill_meta"]:
                seed(t, body)
        elif "def " in body:
            fn = re.search(r"^def (\w+)\(", body, re.M)
            seed("skill_source", (fn.group(1) if fn else "place") + "\n" + body)
            seed("llm_answer", "```python\n" + body + "\n```\n")
    for m in re.finditer(r'--scene "([^"$]+)"', text):
        seed("scene_spec", m.group(1))
        seed("llm_answer", json.dumps({"spec": m.group(1)}))
    for m in re.finditer(r"--check[= ]\"([^\"$]+)\"", text):
        seed("check", m.group(1))
    for m in re.finditer(r"--check[= ]'([^'$]+)'", text):
        seed("check", m.group(1))

# ---- checks, specs, answers, messages, skill sources: the literals of their unit tests ----
for s in literals("tests/engine/oracle_test.cpp"):
    if "(" in s:
        seed("check", s)
for s in literals("tests/sim/scene_spec_test.cpp"):
    seed("scene_spec", s)
for s in literals("tests/prompts/answer_test.cpp"):
    seed("llm_answer", s)
    if "def " in s:
        fn = re.search(r"^def (\w+)\(", s, re.M)
        seed("skill_source", (fn.group(1) if fn else "place") + "\n" + s)
for s in literals("tests/repo_format/message_test.cpp"):
    seed("message", s)
for s in literals("tests/engine/skills_test.cpp"):
    if "def " in s:
        fn = re.search(r"^def (\w+)\(", s, re.M)
        seed("skill_source", (fn.group(1) if fn else "place") + "\n" + s)
for s in literals("tests/engine/llm_test.cpp"):
    if is_json(s):
        seed("chat_response", s)
        seed("cassette", s + "\n")

# ---- the demo cassette: whole lines, the answers, and the answers' text ----
for line in read("scripts/demo/cassette.jsonl").splitlines():
    if not line.strip():
        continue
    seed("cassette", line + "\n")
    try:
        entry = json.loads(line)
    except ValueError:
        continue
    response = entry.get("response", {})
    seed("chat_response", json.dumps(response))
    for choice in response.get("choices", []):
        content = (choice.get("message") or {}).get("content")
        if isinstance(content, str):
            seed("llm_answer", content)
            fn = re.search(r"^def (\w+)\(", content, re.M)
            if fn:
                code = re.sub(r"^```\w*\n|```\s*$", "", content.strip(), flags=re.M)
                seed("skill_source", fn.group(1) + "\n" + code)
    for m in (entry.get("request") or {}).get("messages", []):
        if isinstance(m.get("content"), str) and m.get("role") == "user":
            for spec in re.findall(r'"spec": "([^"]+)"', m["content"]):
                seed("scene_spec", spec)

# ---- commit messages: this repository's history (plain git messages, some with trailers) ----
try:
    log = subprocess.run(["git", "-C", SRC, "log", "-n", "300", "--format=%B%x00"], capture_output=True, check=True).stdout
    for msg in log.split(b"\0"):
        seed("message", msg.lstrip(b"\n"))
except (OSError, subprocess.CalledProcessError):
    pass  # not a git checkout (a source tarball): the committed seeds remain

for t in sorted(counts):
    print(f"seeds: {t}: {counts[t]}", file=sys.stderr)
