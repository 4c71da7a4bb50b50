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


# ---- cap_options skill files (skl import cap-options) --------------------------------------------

# Modules whose names every rollout's namespace already holds: importing them is a no-op there.
_NAMESPACE_MODULES = ("utils.core_types", "utils.core_primitives", "utils")


def _is_docstring(node):
    return isinstance(node, ast.Expr) and isinstance(getattr(node, "value", None), ast.Constant) and \
        isinstance(node.value.value, str)


def _multiline_strings(node):
    """Lines of string constants in `node` that span lines and are not docstrings."""
    docs = set()
    for n in ast.walk(node):
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Module)) and n.body and \
                _is_docstring(n.body[0]):
            docs.add(id(n.body[0].value))
    return sorted(n.lineno for n in ast.walk(node) if isinstance(n, ast.Constant) and isinstance(n.value, str)
                  and n.end_lineno != n.lineno and id(n) not in docs)


def cap_convert(code, name):
    """A cap_options skill file as one skl skill (SPEC §11, docs/IMPORT.md): the top-level
    `def NAME(` keeps its header; imports of utils.core_types/core_primitives are dropped (every
    rollout has those names), other imports, helper functions, classes and top-level statements
    move, in their order, to the top of the function's body; a module docstring becomes the
    function's docstring when it has none (else it is dropped). Returns {"source", "conversions"
    (one line each), "defs" (the other top-level functions), "calls"} or {"error"}."""
    filename = "skills/%s/code.py" % name
    tree, err = parse(code, filename)
    if err:
        return {"error": err["message"] + (" (line %d)" % err["line"] if err.get("line") else "")}
    lines = code.splitlines()
    body = list(tree.body)
    module_doc = None
    if body and _is_docstring(body[0]):
        module_doc = body.pop(0)
    fns = [n for n in body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.name == name]
    if not fns:
        found = ", ".join("'%s'" % n.name for n in body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)))
        return {"error": "the file defines no function '%s' (functions: %s)" % (name, found or "none")}
    fn = fns[-1]  # as Python: a later definition replaces an earlier one
    conversions, moved, defs = [], [], []
    for n in body:
        if n is fn:
            continue
        if isinstance(n, ast.ImportFrom) and not n.level and (n.module or "") in _NAMESPACE_MODULES:
            conversions.append("line %d: dropped 'from %s import ...' (every rollout has those names)" %
                               (n.lineno, n.module))
            continue
        if isinstance(n, ast.Import) and all(a.name in _NAMESPACE_MODULES and a.asname is None for a in n.names):
            conversions.append("line %d: dropped 'import %s' (every rollout has those names)" %
                               (n.lineno, ", ".join(a.name for a in n.names)))
            continue
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)):
            defs.append(n.name)
            what = "function '%s'" % n.name if n.name != name else "an earlier definition of '%s'" % name
            if n.name == name:
                conversions.append("line %d: dropped %s (the later one is the one that ran)" % (n.lineno, what))
                continue
            conversions.append("line %d: moved %s into %s()" % (n.lineno, what, name))
        elif isinstance(n, (ast.Import, ast.ImportFrom)):
            conversions.append("line %d: moved the import into %s()" % (n.lineno, name))
        elif isinstance(n, ast.ClassDef):
            conversions.append("line %d: moved class '%s' into %s()" % (n.lineno, n.name, name))
        else:
            conversions.append("line %d: moved a top-level statement into %s()" % (n.lineno, name))
        bad = _multiline_strings(n)
        if bad:
            return {"error": "line %d: a string spanning lines would change if moved into %s(): convert the file "
                             "by hand" % (bad[0], name)}
        moved.append(n)
    start = fn.decorator_list[0].lineno if fn.decorator_list else fn.lineno
    first = fn.body[0]
    if first.lineno == fn.lineno:
        return {"error": "line %d: the body of '%s' is on its def line: convert the file by hand" % (fn.lineno, name)}
    has_doc = _is_docstring(first)
    header_end = first.end_lineno if has_doc else first.lineno - 1
    body_line = fn.body[1] if has_doc and len(fn.body) > 1 else first
    indent = lines[body_line.lineno - 1][:len(lines[body_line.lineno - 1]) - len(lines[body_line.lineno - 1].lstrip())] \
        or "    "
    out = lines[start - 1:header_end]
    if module_doc is not None:
        if has_doc:
            conversions.append("line %d: dropped the module docstring (%s() has its own)" % (module_doc.lineno, name))
        else:
            doc = ast.get_docstring(tree, clean=True) or ""
            out.append(indent + '"""' + doc.replace("\\", "\\\\").replace('"""', '\\"\\"\\"').replace("\n", "\n" + indent)
                       + '"""')
            conversions.append("line %d: the module docstring became %s()'s docstring" % (module_doc.lineno, name))
    for n in moved:
        s = n.decorator_list[0].lineno if getattr(n, "decorator_list", None) else n.lineno
        for ln in lines[s - 1:n.end_lineno]:
            out.append(indent + ln if ln.strip() else "")
    out.extend(lines[header_end:fn.end_lineno])
    source = "\n".join(out) + "\n"
    new_tree, err = parse(source, filename)
    if err:
        return {"error": "the converted source does not parse: %s (line %d)" % (err["message"], err.get("line", 0))}
    return {"source": source, "conversions": conversions, "defs": defs, "calls": called_names(new_tree)}


def free_calls(code, filename="<code>"):
    """Names the code calls that it does not define itself (functions, classes, assignments,
    imports, loop and comprehension variables) and that are not Python builtins: what must come
    from the namespace (primitives, types) or from skills. {"calls": [...]} or {"error"}."""
    import builtins
    tree, err = parse(code, filename)
    if err:
        return {"error": err}
    defined = set()
    for n in ast.walk(tree):
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            defined.add(n.name)
            for a in n.args.args + n.args.kwonlyargs + n.args.posonlyargs if not isinstance(n, ast.ClassDef) else []:
                defined.add(a.arg)
        elif isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store):
            defined.add(n.id)
        elif isinstance(n, (ast.Import, ast.ImportFrom)):
            for a in n.names:
                defined.add((a.asname or a.name).split(".")[0])
        elif isinstance(n, ast.arg):
            defined.add(n.arg)
    return {"calls": [c for c in called_names(tree) if c not in defined and not hasattr(builtins, c)]}
