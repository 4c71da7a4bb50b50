"""Parsing helpers for the teaching loop (SPEC §6.1): with Python's own ast, never by executing
code. Each returns plain data (dicts of str, int, list) for the C++ side."""

import ast

import skl_policy


def _syntax_error(e, filename):
    return {"kind": "syntax", "type": type(e).__name__, "message": e.msg, "file": filename,
            "line": e.lineno or 0, "column": e.offset or 0, "text": (e.text or "").rstrip("\n")}


def parse(code, filename="<code>"):
    """(tree, None) or (None, error)."""
    try:
        return ast.parse(code, filename=filename), None
    except (SyntaxError, ValueError) as e:  # ValueError: null bytes
        if isinstance(e, SyntaxError):
            return None, _syntax_error(e, filename)
        return None, {"kind": "syntax", "type": "SyntaxError", "message": str(e), "file": filename, "line": 0,
                      "column": 0, "text": ""}
    except (RecursionError, MemoryError):
        return None, {"kind": "syntax", "type": "SyntaxError", "message": "the code is nested too deeply to parse",
                      "file": filename, "line": 0, "column": 0, "text": ""}


def called_names(tree):
    """Names called as functions anywhere in the tree (f(...) with f a plain name), sorted."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            names.add(node.func.id)
    return sorted(names)


def referenced_names(tree):
    """Names read anywhere in the tree (calls, and values such as `step = stack_on` or
    `map(lift, objs)`), sorted: what may use a skill, so the runtime loads it."""
    return sorted({node.id for node in ast.walk(tree) if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Load)})


def imports(tree):
    """(module, line) for every import in the tree."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.extend((a.name, node.lineno) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                out.append(("." * node.level + (node.module or ""), node.lineno))
            else:
                out.append((node.module or "", node.lineno))
    return out


def import_problems(tree):
    problems = []
    for module, line in imports(tree):
        if module.startswith(".") or not skl_policy.allowed(module):
            problems.append({"line": line, "message": f"line {line}: import of '{module}' is not allowed "
                             f"(allowed: {skl_policy.describe_allowed()})"})
    return problems


def calls(code, filename="<code>"):
    tree, err = parse(code, filename)
    if err:
        return {"error": err}
    return {"calls": called_names(tree)}


def _docstring(fn):
    return ast.get_docstring(fn, clean=True) or ""


def _header_text(code, fn):
    """The def line(s) and the docstring, as written in the source."""
    lines = code.splitlines()
    body0 = fn.body[0]
    end = body0.end_lineno if (isinstance(body0, ast.Expr) and isinstance(getattr(body0, "value", None), ast.Constant)
                               and isinstance(body0.value.value, str)) else body0.lineno - 1
    start = (fn.decorator_list[0].lineno if fn.decorator_list else fn.lineno)
    return "\n".join(lines[start - 1:end]) + "\n"


def header(code, filename="<code>"):
    """A skill's name, signature, docstring and header text (def line + docstring)."""
    tree, err = parse(code, filename)
    if err:
        return {"error": err}
    defs = [n for n in tree.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]
    if len(defs) != 1:
        return {"error": {"kind": "shape", "type": "ValueError", "message":
                          f"expected one function definition, found {len(defs)}", "file": filename, "line": 0,
                          "column": 0, "text": ""}}
    fn = defs[0]
    sig = ast.unparse(fn.args)
    return {"name": fn.name, "signature": f"{fn.name}({sig})", "docstring": _docstring(fn),
            "header": _header_text(code, fn), "line": fn.lineno}


def split(code, expected_name="", filename="<answer>"):
    """Splits an answer into one function definition plus flat task code. Problems (a second
    function, a class, an import outside the allowed set, the wrong name) are listed, each with
    its line; the split is still given when the shape allows it."""
    tree, err = parse(code, filename)
    if err:
        return {"error": err}
    lines = code.splitlines(keepends=True)
    problems = import_problems(tree)
    defs = [n for n in tree.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]
    classes = [n for n in tree.body if isinstance(n, ast.ClassDef)]
    for c in classes:
        problems.append({"line": c.lineno, "message": f"line {c.lineno}: defines class '{c.name}'; "
                         "only one function (the skill) and flat task code are allowed"})
    fn = None
    if expected_name:
        named = [d for d in defs if d.name == expected_name]
        if not named:
            found = ", ".join(f"'{d.name}'" for d in defs) or "none"
            problems.append({"line": 0, "message": f"no definition of '{expected_name}' (functions defined: {found})"})
        fn = named[0] if named else None
    elif defs:
        fn = defs[0]
    for d in defs:
        if d is not fn:
            problems.append({"line": d.lineno, "message": f"line {d.lineno}: defines another function '{d.name}'; "
                             f"only {('one function, ' + repr(fn.name)) if fn else 'one function'} is allowed"})
    function_source, task_lines = "", []
    taken = set()
    if fn is not None:
        start = fn.decorator_list[0].lineno if fn.decorator_list else fn.lineno
        function_source = "".join(lines[start - 1:fn.end_lineno])
        taken = set(range(start, fn.end_lineno + 1))
    # Everything else at top level, in order, is the task code (other defs included, so nothing is
    # lost: the problems above already say they are not allowed).
    for i, line in enumerate(lines, start=1):
        if i not in taken:
            task_lines.append(line)
    task = "".join(task_lines).strip("\n")
    return {"function": fn.name if fn else "", "function_source": function_source,
            "task_code": task + ("\n" if task else ""), "problems": problems,
            "calls": called_names(tree)}


def check(code, filename="<code>"):
    """Problems of code that must be flat task code or one skill: imports outside the allowed
    set and more than one function or any class."""
    tree, err = parse(code, filename)
    if err:
        return {"error": err}
    problems = import_problems(tree)
    defs = [n for n in tree.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]
    if len(defs) > 1:
        for d in defs[1:]:
            problems.append({"line": d.lineno, "message": f"line {d.lineno}: defines another function '{d.name}'; "
                             f"only one function ('{defs[0].name}') is allowed"})
    for c in (n for n in tree.body if isinstance(n, ast.ClassDef)):
        problems.append({"line": c.lineno, "message": f"line {c.lineno}: defines class '{c.name}'; not allowed"})
    return {"problems": problems, "calls": called_names(tree)}
