"""Reads the pickles of a cap_options memory (shared/CAP-OPTIONS-NOTES.md, "Memory directory and
pickles") as plain data, for `skl import cap-options`. Runs only in a confined child of
skl-runtime (zygote.cpp, op "unpickle"): a pickle is untrusted input.

The unpickler resolves a small list of globals and refuses every other one, so a pickle can build
nothing but plain records, numpy arrays and rotations; no class of cap_options is imported (none
exists here) and none of their methods runs. What each record held is returned as JSON-ready data
in the shapes `read` documents; the C++ side validates every field again."""

import io
import math
import pickle

import numpy

# cap_options' classes, rebuilt as plain records: the pickle's state goes into a dict, nothing of
# theirs runs. Module and class names as cap_options pickles them.
_RECORD_CLASSES = {
    ("agents.model.example", "TaskExample"),
    ("agents.model.environment_configuration", "EnvironmentConfiguration"),
    ("agents.model.skill", "Skill"),
    ("utils.core_types", "TaskObject"),
    ("utils.core_types", "Pose"),
    ("utils.core_types", "Point3D"),
    ("utils.core_types", "AABBBoundingBox"),
    ("utils.core_types", "Workspace"),
}


class Record:
    """A cap_options object: its class name, the constructor arguments a REDUCE gave it and the
    state a BUILD gave it (a dict, or anything else under 'state')."""

    kind = ""

    def __new__(cls, *args, **kwargs):  # NEWOBJ calls this without __init__
        self = object.__new__(cls)
        self.args, self.fields = [], {}
        return self

    def __init__(self, *args, **kwargs):
        self.args = list(args)
        self.fields = dict(kwargs)

    def __setstate__(self, state):
        if isinstance(state, tuple) and len(state) == 2 and (state[0] is None or isinstance(state[0], dict)):
            state = dict(state[0] or {}, **(state[1] or {}))  # (dict, slots)
        if isinstance(state, dict):
            self.fields.update({str(k): v for k, v in state.items()})
        else:
            self.fields["state"] = state

    def get(self, name, default=None):
        return self.fields.get(name, default)


_record_types = {}


def _record_type(module, name):
    key = (module, name)
    if key not in _record_types:
        _record_types[key] = type(name, (Record,), {"kind": name, "__module__": "skl_capread.records"})
    return _record_types[key]


class Rotation:
    """scipy's Rotation as pickled: NEWOBJ, then BUILD with (quat array (1, 4) or (4,), single)."""

    state = None

    def __init__(self, *args):
        self.state = args

    def __setstate__(self, state):
        self.state = state

    def quat(self):
        s = self.state
        q = _plain(s[0] if isinstance(s, tuple) and s else s)
        q = numpy.asarray(q, dtype=float).reshape(-1)
        if q.size != 4:
            raise pickle.UnpicklingError("a Rotation's state is not one quaternion")
        return [float(x) for x in q]


class UUID:
    """uuid.UUID as pickled: NEWOBJ, then BUILD with {'int': ..., 'is_safe': ...}."""

    fields = {}

    def __init__(self, *args):
        self.fields = {}

    def __setstate__(self, state):
        self.fields = state if isinstance(state, dict) else {"int": state}

    def text(self):
        v = self.fields.get("int")
        if not isinstance(v, int) or not 0 <= v < (1 << 128):
            raise pickle.UnpicklingError("a UUID has no 128-bit value")
        h = "%032x" % v
        return "%s-%s-%s-%s-%s" % (h[:8], h[8:12], h[12:16], h[16:20], h[20:])


def _safe_uuid(value=None):
    return value


# ---- numpy, without numpy's C code ever seeing the pickle's state ---------------------------------
# numpy's own dtype and array reconstruction trust their state (a BUILD can give a dtype fields or
# subarrays that read beyond its buffer, or object items over raw bytes). So the pickle only ever
# reaches these stand-ins, which accept plain numeric and text dtypes and arrays whose bytes match
# their shape, and build the numpy values themselves.

_KINDS = {"b", "i", "u", "f", "c", "U"}
_MAX_ITEMS = 1 << 24  # an example's image is 480 x 640 x 3 = 921,600


class DType:
    """numpy.dtype(spec, align, copy) as pickled, then BUILD with (version, byteorder, subarray,
    names, fields, elsize, alignment, flags): only a plain numeric or text dtype, or 'O'."""

    def __init__(self, spec="f8", align=False, copy=False):
        if not isinstance(spec, str) or len(spec) > 8:
            raise pickle.UnpicklingError("a numpy dtype that is not a plain type name")
        self.spec = spec
        self.order = "="

    def __setstate__(self, state):
        if not isinstance(state, tuple) or len(state) < 2 or state[1] not in ("<", ">", "|", "="):
            raise pickle.UnpicklingError("a numpy dtype with an unknown state")
        if any(x is not None for x in state[2:5]):
            raise pickle.UnpicklingError("a numpy dtype with fields or a subarray: refused")
        self.order = state[1]

    def numpy(self):
        if self.spec == "O":
            return numpy.dtype(object)
        try:
            dt = numpy.dtype(self.spec)
        except TypeError:
            raise pickle.UnpicklingError("an unknown numpy dtype '%s'" % self.spec)
        if dt.kind not in _KINDS or dt.fields is not None or dt.subdtype is not None:
            raise pickle.UnpicklingError("numpy dtype '%s' is not a plain number or text" % self.spec)
        return dt.newbyteorder(self.order) if self.order in "<>" else dt


class Array:
    """An ndarray as pickled (_reconstruct, then BUILD with (version, shape, dtype, fortran,
    data)); .value is the numpy array built from checked bytes (or, for dtype object, items)."""

    def __init__(self, *args):
        self.value = None

    def __setstate__(self, state):
        if not isinstance(state, tuple) or len(state) != 5:
            raise pickle.UnpicklingError("an ndarray with an unknown state")
        _, shape, dtype, fortran, data = state
        if not isinstance(dtype, DType) or not isinstance(shape, tuple) or \
                not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in shape) or len(shape) > 8:
            raise pickle.UnpicklingError("an ndarray with a bad shape or dtype")
        count = 1
        for n in shape:
            count *= n
        if count > _MAX_ITEMS:
            raise pickle.UnpicklingError("an ndarray of more than %d items" % _MAX_ITEMS)
        dt = dtype.numpy()
        if dt == numpy.dtype(object):
            if not isinstance(data, list) or len(data) != count:
                raise pickle.UnpicklingError("an object ndarray whose items do not match its shape")
            a = numpy.empty(count, dtype=object)
            for i, x in enumerate(data):
                a[i] = x
        else:
            if not isinstance(data, (bytes, bytearray)) or len(data) != count * dt.itemsize:
                raise pickle.UnpicklingError("an ndarray whose bytes do not match its shape")
            a = numpy.frombuffer(bytes(data), dtype=dt).copy()
        self.value = a.reshape(shape, order="F" if fortran else "C")


def _reconstruct(cls=None, shape=None, typecode=None):
    return Array()


def _scalar(dtype, data=None):
    if not isinstance(dtype, DType):
        raise pickle.UnpicklingError("a numpy scalar without a dtype")
    dt = dtype.numpy()
    if dt == numpy.dtype(object):
        return data
    if not isinstance(data, (bytes, bytearray)) or len(data) != dt.itemsize:
        raise pickle.UnpicklingError("a numpy scalar whose bytes do not match its dtype")
    return numpy.frombuffer(bytes(data), dtype=dt)[0].item()


def _ndarray(shape=(0,), dtype=None, buffer=None, *rest):
    """numpy.ndarray(shape, dtype, buffer) called by a REDUCE: the same checks as Array."""
    a = Array()
    if isinstance(shape, int):
        shape = (shape,)
    a.__setstate__((1, tuple(shape), dtype if isinstance(dtype, DType) else DType("f8"), False,
                    b"" if buffer is None else buffer))
    return a


def _plain(v):
    """An Array's numpy value; anything else as it is."""
    return v.value if isinstance(v, Array) else v


class Unpickler(pickle.Unpickler):
    def find_class(self, module, name):
        if (module, name) in _RECORD_CLASSES:
            return _record_type(module, name)
        if module in ("numpy.core.multiarray", "numpy._core.multiarray") and name in ("_reconstruct", "scalar"):
            return _reconstruct if name == "_reconstruct" else _scalar
        if module == "numpy" and name in ("ndarray", "dtype"):
            return _ndarray if name == "ndarray" else DType
        if module == "scipy.spatial.transform._rotation" and name == "Rotation":
            return Rotation
        if module == "uuid" and name == "UUID":
            return UUID
        if module == "uuid" and name == "SafeUUID":
            return _safe_uuid
        if module == "builtins" and name in ("set", "frozenset", "tuple", "list", "dict", "complex"):
            return {"set": set, "frozenset": frozenset, "tuple": tuple, "list": list, "dict": dict,
                    "complex": complex}[name]
        if module == "copyreg" and name == "_reconstructor":
            return _reconstructor
        raise pickle.UnpicklingError("the pickle refers to %s.%s, which a cap_options memory does not hold: "
                                     "refused" % (module, name))


def _reconstructor(cls, base, state):
    """copyreg._reconstructor for protocol-0/1 pickles of plain classes: only records."""
    if not (isinstance(cls, type) and issubclass(cls, (Record, Rotation, UUID))):
        raise pickle.UnpicklingError("copyreg._reconstructor of something that is not a cap_options record")
    obj = cls.__new__(cls)
    if state is not None:
        obj.__setstate__(state)
    return obj


# ---- to plain data -------------------------------------------------------------------------------

class Bad(Exception):
    pass


def _num(v, what):
    if isinstance(v, bool) or not isinstance(v, (int, float, numpy.integer, numpy.floating)):
        raise Bad("%s is not a number" % what)
    f = float(v)
    if not math.isfinite(f):
        raise Bad("%s is not finite" % what)
    return f


def _vec(v, n, what):
    v = _plain(v)
    if isinstance(v, Record) and v.kind == "Point3D":
        return [_num(v.get(k), "%s.%s" % (what, k)) for k in ("x", "y", "z")]
    a = numpy.asarray(v, dtype=object).reshape(-1) if isinstance(v, (list, tuple, numpy.ndarray)) else None
    if a is None or len(a) != n:
        raise Bad("%s is not %d numbers" % (what, n))
    return [_num(x, "%s[%d]" % (what, i)) for i, x in enumerate(a)]


def _text(v, what, optional=False):
    if v is None and optional:
        return None
    if isinstance(v, numpy.str_):
        v = str(v)
    if not isinstance(v, str):
        raise Bad("%s is not text" % what)
    return v


def _object(obj, pose, what):
    if not (isinstance(obj, Record) and obj.kind == "TaskObject"):
        raise Bad("%s is not a TaskObject" % what)
    if not (isinstance(pose, Record) and pose.kind == "Pose"):
        raise Bad("%s has no Pose" % what)
    size = _plain(obj.get("size"))
    size_list = list(numpy.asarray(size, dtype=object).reshape(-1)) if size is not None else []
    rot = pose.get("rotation")
    if not isinstance(rot, Rotation):
        raise Bad("%s's rotation is not a scipy Rotation" % what)
    oid = obj.get("id")
    if isinstance(oid, (numpy.integer,)):
        oid = int(oid)
    if isinstance(oid, bool) or not isinstance(oid, (int, str)):
        raise Bad("%s's id is neither an integer nor text" % what)
    color = obj.get("color")
    if color is not None and not isinstance(color, str):
        color = str(color) if isinstance(color, numpy.str_) else None
    return {
        "id": str(oid),
        "type": _text(obj.get("objectType"), what + ".objectType"),
        "category": _text(obj.get("category", "rigid"), what + ".category"),
        "color": color,
        "size": [_num(x, "%s.size[%d]" % (what, i)) for i, x in enumerate(size_list)],
        "position": _vec(pose.get("position"), 3, what + ".position"),
        "quaternion": rot.quat(),
    }


def _config(cfg, what):
    if cfg is None:
        return None
    if not (isinstance(cfg, Record) and cfg.kind == "EnvironmentConfiguration"):
        raise Bad("%s is not an EnvironmentConfiguration" % what)
    pairs = cfg.get("objects_with_poses")
    if not isinstance(pairs, (list, tuple)):
        raise Bad("%s.objects_with_poses is not a list" % what)
    out = []
    for i, pair in enumerate(pairs):
        if not (isinstance(pair, (list, tuple)) and len(pair) == 2):
            raise Bad("%s.objects_with_poses[%d] is not an (object, pose) pair" % (what, i))
        out.append(_object(pair[0], pair[1], "%s.objects_with_poses[%d]" % (what, i)))
    return out


def _uuid_text(v, what):
    if isinstance(v, UUID):
        return v.text()
    return _text(v, what)


def read(data, kind):
    """kind "example": {id, task, code, skill_code (or None), initial (objects), final (objects or
    None)}; kind "skill": {name, code, task_examples (ids), is_core_primitive}. An object is {id,
    type, category, color (or None), size (numbers as recorded), position, quaternion (x y z w)}.
    Raises Bad or pickle.UnpicklingError with a message."""
    value = Unpickler(io.BytesIO(data)).load()
    if kind == "example":
        if not (isinstance(value, Record) and value.kind == "TaskExample"):
            raise Bad("it does not hold a TaskExample")
        return {
            "id": _uuid_text(value.get("id"), "id"),
            "task": _text(value.get("task"), "task"),
            "code": _text(value.get("code"), "code"),
            "skill_code": _text(value.get("skill_code"), "skill_code", optional=True),
            "initial": _config(value.get("initial_config"), "initial_config"),
            "final": _config(value.get("final_config"), "final_config"),
        }
    if kind == "skill":
        if not (isinstance(value, Record) and value.kind == "Skill"):
            raise Bad("it does not hold a Skill")
        examples = value.get("_task_examples") or []
        if not isinstance(examples, (list, tuple)):
            raise Bad("_task_examples is not a list")
        return {
            "name": _text(value.get("name"), "name"),
            "code": _text(value.get("code"), "code", optional=True),
            "task_examples": [_uuid_text(e, "_task_examples[%d]" % i) for i, e in enumerate(examples)],
            "is_core_primitive": bool(value.get("is_core_primitive", False)),
        }
    raise Bad("unknown kind '%s'" % kind)


def read_message(data, kind):
    """read() as a reply: {"result": ...} or {"error": message}."""
    try:
        return {"result": read(data, kind)}
    except (Bad, pickle.UnpicklingError) as e:
        return {"error": str(e)}
    except RecursionError:
        return {"error": "the pickle is nested too deeply"}
    except MemoryError:
        return {"error": "the pickle needs more memory than allowed"}
    except Exception as e:  # a malformed stream: EOFError, ValueError, TypeError, ...
        return {"error": "not a readable pickle (%s: %s)" % (type(e).__name__, e)}
