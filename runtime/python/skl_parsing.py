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

import re

# `from <one of these> import names` is dropped: every rollout's namespace already has those names.
_NAMESPACE_MODULES = ("utils.core_types", "utils.core_primitives")


def _is_docstring(node):
    return isinstance(node, ast.Expr) and isinstance(getattr(node, "value", None), ast.Constant) and \
        isinstance(node.value.value, str)


def _source_lines(code):
    """The lines as Python's tokenizer sees them (\\r\\n, \\r, \\n only; str.splitlines() also
    splits on form feeds, U+2028 and others, which Python does not)."""
    return re.split(r"\r\n|\r|\n", code)


def _multiline_strings(node):
    """Lines of string or bytes constants in `node` that span lines and are not docstrings."""
    docs = set()
    for n in ast.walk(node):
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Module)) and n.body and \
                _is_docstring(n.body[0]):
            docs.add(id(n.body[0].value))
    return sorted(n.lineno for n in ast.walk(node) if isinstance(n, ast.Constant) and isinstance(n.value, (str, bytes))
                  and n.end_lineno != n.lineno and id(n) not in docs)


def _immutable_constant(node):
    try:
        v = ast.literal_eval(node)
    except (ValueError, TypeError, SyntaxError, MemoryError, RecursionError):
        return False

    def ok(x):
        return x is None or isinstance(x, (bool, int, float, complex, str, bytes)) or \
            (isinstance(x, (tuple, frozenset)) and all(ok(y) for y in x))
    return ok(v)


def _bound_names(node):
    """Names a top-level statement binds at module level."""
    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
        return {node.name}
    if isinstance(node, (ast.Import, ast.ImportFrom)):
        return {(a.asname or a.name).split(".")[0] for a in node.names}
    out = set()
    for n in ast.walk(node):
        if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store):
            out.add(n.id)
    return out


def _function_locals(fn):
    """Parameters and names assigned in fn's own body (not in nested functions)."""
    a = fn.args
    names = {x.arg for x in a.posonlyargs + a.args + a.kwonlyargs}
    names |= {x.arg for x in (a.vararg, a.kwarg) if x is not None}
    stack = list(fn.body)
    while stack:
        n = stack.pop()
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(n.name)
            continue
        if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store):
            names.add(n.id)
        elif isinstance(n, (ast.Import, ast.ImportFrom)):
            names |= {(x.asname or x.name).split(".")[0] for x in n.names}
        stack.extend(ast.iter_child_nodes(n))
    return names


def _free_names(node):
    """Names a moved statement reads that it does not bind itself (approximately: loads minus its
    own parameters and stores)."""
    loads = {n.id for n in ast.walk(node) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)}
    stores = {n.id for n in ast.walk(node) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}
    params = {x.arg for x in ast.walk(node) if isinstance(x, ast.arg)}
    return loads - stores - params


def _is_main_guard(node):
    t = getattr(node, "test", None)
    return isinstance(node, ast.If) and isinstance(t, ast.Compare) and isinstance(t.left, ast.Name) and \
        t.left.id == "__name__"


def cap_convert(code, name):
    """A cap_options skill file as one skl skill (SPEC §11, docs/IMPORT.md), only where that keeps
    its behaviour. The top-level `def NAME(` keeps its header; `from utils.core_types import ...`
    and `from utils.core_primitives import ...` (without aliases) are dropped, every rollout has
    those names; other imports, helper functions, classes and constants move, in their order, to
    the top of the function's body; an `if __name__ == ...` block (test code) is dropped; a module
    docstring becomes the function's docstring when it has none (else it is dropped). Anything
    whose meaning would change when moved is refused with the line: module state other than an
    immutable constant, a top-level call, `global`, a moved name the function also binds or
    that a helper reads while the function binds it, a moved name in the def's decorators,
    defaults or annotations, two definitions of NAME, statements sharing a line, strings spanning
    lines. Returns {"source", "conversions" (one line each), "defs" (the other top-level
    functions), "calls"} or {"error"}."""
    filename = "skills/%s/code.py" % name
    tree, err = parse(code, filename)
    if err:
        return {"error": err["message"] + (" (line %d)" % err["line"] if err.get("line") else "")}
    lines = _source_lines(code)

    def refuse(line, why):
        return {"error": "line %d: %s: convert the file by hand" % (line, why)}

    body = list(tree.body)
    module_doc = None
    if body and _is_docstring(body[0]):
        module_doc = body.pop(0)
    fns = [n for n in body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.name == name]
    if not fns:
        found = ", ".join("'%s'" % n.name for n in body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)))
        return {"error": "the file defines no function '%s' (functions: %s)" % (name, found or "none")}
    if len(fns) > 1:
        return refuse(fns[1].lineno, "'%s' is defined twice" % name)
    fn = fns[0]
    for n in ast.walk(tree):
        if isinstance(n, (ast.Global, ast.Nonlocal)):
            return refuse(n.lineno, "'%s' would mean something else inside %s()" %
                          ("global" if isinstance(n, ast.Global) else "nonlocal", name))
    starts = {}
    for n in tree.body:
        first = n.decorator_list[0].lineno if getattr(n, "decorator_list", None) else n.lineno
        for other_line in range(first, n.end_lineno + 1):
            if other_line in starts:
                return refuse(other_line, "two statements share a line")
            starts[other_line] = n
    conversions, moved, defs = [], [], []
    for n in body:
        if n is fn:
            continue
        if isinstance(n, ast.ImportFrom) and not n.level and (n.module or "") in _NAMESPACE_MODULES and \
                all(a.asname is None for a in n.names):
            conversions.append("line %d: dropped 'from %s import ...' (every rollout has those names)" %
                               (n.lineno, n.module))
            continue
        if _is_main_guard(n):
            conversions.append("line %d: dropped the 'if __name__ == ...' block (test code, not part of the skill)" % n.lineno)
            continue
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)):
            defs.append(n.name)
            conversions.append("line %d: moved function '%s' into %s()" % (n.lineno, n.name, name))
        elif isinstance(n, ast.ClassDef):
            conversions.append("line %d: moved class '%s' into %s()" % (n.lineno, n.name, name))
        elif isinstance(n, (ast.Import, ast.ImportFrom)):
            modules = [a.name for a in n.names] if isinstance(n, ast.Import) else [n.module or ""]
            bad = [m for m in modules if n.__class__ is ast.ImportFrom and n.level or not skl_policy.allowed(m)]
            conversions.append("line %d: moved the import into %s()%s" % (
                n.lineno, name, "; skl does not allow importing %s: the skill will raise ImportError" %
                ", ".join("'%s'" % m for m in bad) if bad else ""))
        elif isinstance(n, (ast.Assign, ast.AnnAssign)) and n.value is not None and _immutable_constant(n.value) and \
                all(isinstance(t, ast.Name) for t in (n.targets if isinstance(n, ast.Assign) else [n.target])):
            conversions.append("line %d: moved the constant %s into %s()" % (
                n.lineno, ", ".join(sorted(_bound_names(n))), name))
        elif isinstance(n, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
            return refuse(n.lineno, "module state made again on every call of %s() once moved (only immutable "
                                    "constants move)" % name)
        elif isinstance(n, ast.Expr):
            return refuse(n.lineno, "a top-level expression would run on every call of %s()" % name)
        else:
            return refuse(n.lineno, "a top-level %s would run on every call of %s()" % (type(n).__name__, name))
        bad = _multiline_strings(n)
        if bad:
            return refuse(bad[0], "a string spanning lines would change if moved into %s()" % name)
        moved.append(n)
    # What moves must mean the same inside the function.
    local = _function_locals(fn)
    header_names = set()
    for part in fn.decorator_list + fn.args.defaults + [d for d in fn.args.kw_defaults if d is not None] + \
            [x.annotation for x in fn.args.posonlyargs + fn.args.args + fn.args.kwonlyargs if x.annotation] + \
            ([fn.returns] if fn.returns else []):
        header_names |= {x.id for x in ast.walk(part) if isinstance(x, ast.Name)}
    for n in moved:
        for b in sorted(_bound_names(n)):
            if b in local:
                return refuse(n.lineno, "'%s' is both module-level and local to %s()" % (b, name))
            if b in header_names:
                return refuse(n.lineno, "'%s' is used by the def line of %s(), before its body runs" % (b, name))
            if b == name:
                return refuse(n.lineno, "it rebinds '%s'" % name)
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            for f in sorted(_free_names(n) & local):
                return refuse(n.lineno, "'%s' reads '%s', which %s() binds: moved, it would see %s()'s" %
                              (n.name, f, name, name))
    start = fn.decorator_list[0].lineno if fn.decorator_list else fn.lineno
    first = fn.body[0]
    if first.lineno == fn.lineno:
        return refuse(fn.lineno, "the body of '%s' is on its def line" % name)
    has_doc = _is_docstring(first)
    header_end = first.end_lineno if has_doc else first.lineno - 1
    body_line = lines[(fn.body[1] if has_doc and len(fn.body) > 1 else first).lineno - 1]
    indent = body_line[:len(body_line) - len(body_line.lstrip())] or "    "
    out = lines[start - 1:header_end]
    if module_doc is not None:
        if has_doc:
            conversions.append("line %d: dropped the module docstring (%s() has its own)" % (module_doc.lineno, name))
        else:
            doc = ast.get_docstring(tree, clean=True) or ""
            literal = '"""' + doc.replace("\n", "\n" + indent) + '"""'
            if '"""' in doc or doc.endswith('"') or "\\" in doc or "\r" in doc:
                literal = repr(doc)
            out.append(indent + literal)
            conversions.append("line %d: the module docstring became %s()'s docstring" % (module_doc.lineno, name))
    for n in moved:
        s0 = n.decorator_list[0].lineno if getattr(n, "decorator_list", None) else n.lineno
        for ln in lines[s0 - 1:n.end_lineno]:
            out.append(indent + ln if ln.strip() else "")
    out.extend(lines[header_end:fn.end_lineno])
    source = "\n".join(out) + "\n"
    new_tree, err = parse(source, filename)
    if err:
        return {"error": "the converted source does not parse: %s (line %d)" % (err["message"], err.get("line", 0))}
    try:
        compile(new_tree, filename, "exec")  # what parses may still not compile; compiling runs nothing
    except (SyntaxError, ValueError) as e:
        return {"error": "the converted source does not compile: %s" % e}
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
