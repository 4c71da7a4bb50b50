"""What skill and task code may import: shared by the runner (an import hook, a convenience
that gives clear messages) and the parsing helpers (which reject such code before it runs). The
boundary is the kernel's (rlimits, Landlock, seccomp), not this list."""

ALLOWED_MODULES = (
    "numpy", "scipy.spatial.transform", "math", "itertools", "functools", "collections", "random",
    "copy", "typing", "dataclasses", "re", "string", "statistics", "enum", "abc", "operator",
    "PIL", "PIL.Image", "PIL.ImageDraw", "PIL.ImageFont",
    "utils", "utils.core_types", "utils.core_primitives",
)


_PACKAGES = ("numpy", "PIL", "utils", "scipy.spatial.transform")


def allowed(name):
    """Whether `import name` is allowed: a listed module, a submodule of a listed package, or the
    parents scipy and scipy.spatial (`from scipy.spatial.transform import Rotation` imports them)."""
    if name in ALLOWED_MODULES or name in ("scipy", "scipy.spatial"):
        return True
    return any(name.startswith(p + ".") for p in _PACKAGES)


def describe_allowed():
    return ", ".join(m for m in ALLOWED_MODULES if "." not in m or m == "scipy.spatial.transform")
