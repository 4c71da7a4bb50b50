"""Runs one rollout's code inside the sandboxed child (SPEC §6.1): one namespace (globals is
locals) with the types, the primitives, np and itertools; then the skills the code calls,
transitively (found with ast); then the task code. Returns plain data; the C++ side adds the
final scene and trajectory and writes the result."""

import builtins
import difflib
import errno
import faulthandler
import io
import itertools
import linecache
import random
import signal
import sys

import numpy as np

import skl_parsing
import skl_policy
import utils.core_primitives as core_primitives
import utils.core_types as core_types

_PRIMITIVES = [n for n in core_primitives.__all__ if n != "RobotError"]
_TYPES = [n for n in core_types.__all__ if n != "np"]
_MAX_FRAMES = 12  # a traceback keeps the first and last frames in user code
_MAX_MESSAGES = 10000  # say() calls kept in the report
_MAX_SAID = 1 << 20    # characters of them
_memory_mb = 0
_file_limit_mb = 64


class LimitExceeded(BaseException):
    """Raised by the runtime's own limits; a BaseException so `except Exception` does not hide it."""


class WallTimeLimit(LimitExceeded):
    pass


class CpuTimeLimit(LimitExceeded):
    pass


class OutputLimit(LimitExceeded):
    pass


class _CappedOutput(io.TextIOBase):
    """sys.stdout and sys.stderr of the code: keeps the first `keep` characters, and past `limit`
    characters in total raises OutputLimit (and keeps raising: catching it does not help)."""

    def __init__(self, keep, limit):
        self._parts, self._kept, self.total = [], 0, 0
        self._keep, self._limit = keep, limit
        self.exceeded = False

    def writable(self):
        return True

    def write(self, s):
        if not isinstance(s, str):
            raise TypeError(f"write() argument must be str, not {type(s).__name__}")
        self.total += len(s)
        if self._kept < self._keep:
            part = s[: self._keep - self._kept]
            self._parts.append(part)
            self._kept += len(part)
        if self.total > self._limit:
            self.exceeded = True
            raise OutputLimit(f"the code printed more than {self._limit} characters")
        return len(s)

    def flush(self):
        pass

    def text(self):
        return "".join(self._parts)


def _restricted_import(real_import):
    def _import(name, globals=None, locals=None, fromlist=(), level=0):
        if level:
            raise ImportError("relative imports are not allowed in skill code")
        if not skl_policy.allowed(name):
            raise ImportError(f"import of '{name}' is not allowed in skill code (allowed: "
                              f"{skl_policy.describe_allowed()})", name=name)
        return real_import(name, globals, locals, fromlist, level)
    return _import


def _namespace(builtins_dict):
    ns = {"__builtins__": builtins_dict, "__name__": "__main__", "np": np, "itertools": itertools}
    for n in _TYPES:
        ns[n] = getattr(core_types, n)
    for n in _PRIMITIVES:
        ns[n] = getattr(core_primitives, n)
    ns["RobotError"] = core_primitives.RobotError
    return ns


def _register_source(filename, code):
    # Tracebacks and the fault handler show the lines of skill and task files.
    linecache.cache[filename] = (len(code), None, code.splitlines(keepends=True), filename)


def _frames(tb, user_files):
    import traceback
    frames = [f for f in traceback.extract_tb(tb) if f.filename in user_files]
    if len(frames) > _MAX_FRAMES:
        frames = frames[: _MAX_FRAMES // 2] + frames[-_MAX_FRAMES // 2:]
    return [{"file": f.filename, "line": f.lineno or 0, "function": f.name, "text": (f.line or "").strip()}
            for f in frames]


def _type_name(e):
    try:
        return type(e).__name__
    except BaseException:
        return "Exception"


def _syntax(e, filename):
    err = SyntaxError(str(e))
    err.filename = filename
    err.lineno = 1
    err.offset = 1
    return err


def _text(e):
    try:
        s = str(e)
        return s if isinstance(s, str) else "<unprintable>"
    except BaseException:
        return "<unprintable>"


def _error(e, user_files, known_names):
    kind = "exception"
    message = _text(e)
    etype = _type_name(e)
    if isinstance(e, SyntaxError):
        err = skl_parsing._syntax_error(e, e.filename or "")
        return err
    if isinstance(e, SystemExit):
        kind = "exit"
        code = e.code
        message = ("the code called sys.exit(" + repr(code) + ")") if code is not None else "the code raised SystemExit"
    elif isinstance(e, KeyboardInterrupt):
        kind = "exit"
        message = "the code raised KeyboardInterrupt"
    elif isinstance(e, LimitExceeded):
        kind = "limit"
    elif isinstance(e, NameError) and getattr(e, "name", None):
        close = difflib.get_close_matches(e.name, known_names, n=3, cutoff=0.6)
        message = (f"name '{e.name}' is not defined: no skill, primitive or variable of that name"
                   + (f"; closest: {', '.join(close)}" if close else ""))
    elif isinstance(e, MemoryError):
        kind = "limit"
        detail = _text(e)
        message = ("the code ran out of memory" + (f" (its limit is {_memory_mb} MB)" if _memory_mb else "")
                   + (f": {detail}" if detail else ""))
    elif isinstance(e, OSError) and getattr(e, "errno", None) == errno.EFBIG:
        kind = "limit"
        message = f"the code wrote a file larger than the {_file_limit_mb} MB limit of its scratch directory"
    elif isinstance(e, RecursionError):
        message = "maximum recursion depth exceeded (unbounded recursion?)"
    frames = _frames(e.__traceback__, user_files)
    last = frames[-1] if frames else {"file": "", "line": 0}
    return {"kind": kind, "type": etype, "message": message, "frames": frames, "file": last["file"],
            "line": last["line"], "column": 0}


def _skill_order(task_calls, skills):
    """The skills the code needs: those it uses (calls or passes as values), and those they use,
    transitively; each after the skills it uses (so a skill's definition is there before anything
    uses it)."""
    order, seen = [], set()
    trees = {}

    def visit(name, depth=0):
        if name in seen or name not in skills or depth > 1000:
            return
        seen.add(name)
        code = skills[name]["code"]
        tree, err = skl_parsing.parse(code, skills[name]["file"])
        trees[name] = (tree, err)
        if tree is not None:
            for callee in skl_parsing.referenced_names(tree):
                visit(callee, depth + 1)
        order.append(name)

    for name in task_calls:
        visit(name)
    return order


def run(request):
    """request: {"task": {"file", "code"}, "skills": {name: {"file", "code"}}, "include": [names],
    "seed": int, "output_keep": int, "output_limit": int, "wall_sec": float, "cpu_sec": float}."""
    global _memory_mb
    _memory_mb = int(request.get("memory_mb", 0))
    core_primitives._reset()
    out = _CappedOutput(int(request.get("output_keep", 64 * 1024)), int(request.get("output_limit", 1 << 20)))
    sys.stdout = sys.stderr = out
    seed = int(request.get("seed", 0))
    random.seed(seed)
    np.random.seed(seed & 0xFFFFFFFF)

    fired = []  # a limit raises once per rollout: a second signal must not land in the handler below

    def on_alarm(signum, frame):
        if not fired:
            fired.append(signum)
            raise WallTimeLimit(f"the code ran longer than the wall-clock limit of {float(request.get('wall_sec', 0)):g} s")

    def on_xcpu(signum, frame):
        if not fired:
            fired.append(signum)
            raise CpuTimeLimit(f"the code used more than the CPU time limit of {float(request.get('cpu_sec', 0)):g} s")

    signal.signal(signal.SIGALRM, on_alarm)
    signal.signal(signal.SIGXCPU, on_xcpu)
    wall = float(request.get("wall_sec", 0))
    if wall > 0:
        signal.setitimer(signal.ITIMER_REAL, wall)
        # Code that swallows the limit is stopped by the simulator process half a second later
        # with SIGABRT, which the fault handler turns into its stack on the fault pipe.

    task = request["task"]
    skills = request.get("skills", {})
    user_files = {task["file"]} | {s["file"] for s in skills.values()}
    for s in skills.values():
        _register_source(s["file"], s["code"])
    _register_source(task["file"], task["code"])

    b = dict(vars(builtins))
    b["__import__"] = _restricted_import(builtins.__import__)
    ns = _namespace(b)
    known = sorted(set(skills) | set(_PRIMITIVES) | set(_TYPES))
    loaded, error = [], None
    try:
        try:
            task_code = compile(task["code"], task["file"], "exec", dont_inherit=True)
        except (SyntaxError, ValueError) as e:
            error = _error(e if isinstance(e, SyntaxError) else _syntax(e, task["file"]), user_files, known)
        else:
            tree, _ = skl_parsing.parse(task["code"], task["file"])
            calls = skl_parsing.referenced_names(tree) if tree is not None else []
            needed = _skill_order(list(calls) + list(request.get("include", [])), skills)
            for name in needed:
                try:
                    code = compile(skills[name]["code"], skills[name]["file"], "exec", dont_inherit=True)
                except (SyntaxError, ValueError) as e:
                    error = _error(e if isinstance(e, SyntaxError) else _syntax(e, skills[name]["file"]), user_files, known)
                    error["message"] = f"skill '{name}' does not compile: " + error["message"]
                    break
                exec(code, ns, ns)
                loaded.append(name)
            if error is None:
                exec(task_code, ns, ns)
    except BaseException as e:  # the code's own errors, exits and our limits alike
        # No limit may interrupt the reporting itself.
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, signal.SIG_IGN)
        signal.signal(signal.SIGXCPU, signal.SIG_IGN)
        try:
            error = _error(e, user_files, known)
        except BaseException:
            error = {"kind": "exception", "type": _type_name(e), "message": "<the exception cannot be described>",
                     "frames": [], "file": "", "line": 0, "column": 0}
        if out.exceeded and error.get("kind") != "limit":
            error = {"kind": "limit", "type": "OutputLimit", "message": f"the code printed more than "
                     f"{request.get('output_limit')} characters", "frames": error.get("frames", []),
                     "file": error.get("file", ""), "line": error.get("line", 0), "column": 0}
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        sys.stdout, sys.stderr = sys.__stdout__, sys.__stderr__
    if error is None and out.exceeded:
        error = {"kind": "limit", "type": "OutputLimit", "message": f"the code printed more than "
                 f"{request.get('output_limit')} characters", "frames": [], "file": "", "line": 0, "column": 0}
    # The report crosses to the simulator process, which takes at most 4 MB of it: what the code
    # said is bounded here, so an honest report of a chatty rollout says so instead of vanishing.
    messages = list(core_primitives._messages)
    said = sum(len(m) for m in messages[:_MAX_MESSAGES + 1])
    if len(messages) > _MAX_MESSAGES or said > _MAX_SAID:
        error = {"kind": "limit", "type": "ResultTooLarge",
                 "message": f"the code said more than the report holds ({len(messages)} messages, "
                            f"{said} characters; at most {_MAX_MESSAGES} and {_MAX_SAID}); the messages were dropped",
                 "frames": (error or {}).get("frames", []), "file": (error or {}).get("file", ""),
                 "line": (error or {}).get("line", 0), "column": 0}
        messages = []
    return {"messages": messages, "output": out.text(), "output_chars": out.total,
            "skills": loaded, "error": error}
