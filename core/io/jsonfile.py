"""JSON documents with the line number of every key (for precise error messages)."""
from __future__ import annotations

import bisect
import json
import math
import os
import re

import numpy as np

from .atomic import atomic_write_text
from .errors import MissionFileError

_NUMBER = re.compile(r"-?(?:0|[1-9]\d*)(?:\.\d+)?(?:[eE][-+]?\d+)?")
_WS = re.compile(r"[ \t\n\r]*")


class JsonDoc:
    """A parsed JSON file: ``data`` plus ``line(*path)`` (1-based line of a key/value).

    ``path`` is a sequence of keys and list indices, e.g. ``line("channels", 1,
    "detectors")``; unknown paths fall back to the nearest known parent.
    """

    def __init__(self, path, data, positions, text):
        self.path = path
        self.data = data
        self._pos = positions
        self._nl = [m.start() for m in re.finditer("\n", text)]

    @property
    def folder(self):
        return os.path.dirname(os.path.abspath(self.path))

    def line(self, *keys):
        keys = tuple(keys)
        while keys and keys not in self._pos:
            keys = keys[:-1]
        pos = self._pos.get(keys, 0)
        return bisect.bisect_right(self._nl, pos - 1) + 1

    def error(self, message, *keys) -> MissionFileError:
        column = ".".join(str(k) for k in keys) if keys else None
        return MissionFileError(self.path, message, line=self.line(*keys), column=column)


def _positions(text):
    """Map key paths to character offsets (text already known to be valid JSON)."""
    pos = {}
    dec = json.JSONDecoder()

    def ws(i):
        return _WS.match(text, i).end()

    def value(i, path):
        i = ws(i)
        pos.setdefault(path, i)
        c = text[i]
        if c == "{":
            i = ws(i + 1)
            if text[i] == "}":
                return i + 1
            while True:
                i = ws(i)
                kstart = i
                key, i = json.decoder.scanstring(text, i + 1)
                pos[path + (key,)] = kstart
                i = ws(i)
                i = value(i + 1, path + (key,))   # skip ':'
                pos[path + (key,)] = kstart
                i = ws(i)
                if text[i] == ",":
                    i += 1
                    continue
                return i + 1
        if c == "[":
            i = ws(i + 1)
            if text[i] == "]":
                return i + 1
            k = 0
            while True:
                i = value(i, path + (k,))
                i = ws(i)
                k += 1
                if text[i] == ",":
                    i += 1
                    continue
                return i + 1
        _, end = dec.raw_decode(text, i)
        return end

    value(0, ())
    return pos


def _reject_constant(name):
    raise ValueError(f"{name} is not allowed in JSON")


def read_json(path, what="JSON file") -> JsonDoc:
    """Parse a UTF-8 JSON file; syntax errors name line and column of the text."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except FileNotFoundError:
        raise MissionFileError(path, f"{what} not found") from None
    except IsADirectoryError:
        raise MissionFileError(path, f"{what} expected, found a folder") from None
    except OSError as exc:
        raise MissionFileError(path, f"cannot read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise MissionFileError(path, "not UTF-8 text", line=line) from None
    try:
        data = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise MissionFileError(path, f"invalid JSON: {exc.msg} (character {exc.colno})",
                               line=exc.lineno) from None
    except ValueError as exc:
        raise MissionFileError(path, f"invalid JSON: {exc}") from None
    return JsonDoc(path, data, _positions(text), text)


def jsonable(value):
    """``value`` with numpy arrays and scalars as lists and Python numbers, dict keys
    as strings, dataclass-like objects as their ``vars()``, and every non-finite
    float (NaN, inf) as None: strict JSON (RFC 8259 has no NaN) that reads back
    everywhere."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if hasattr(value, "__dataclass_fields__"):
        return jsonable(dict(vars(value)))
    return value


def json_text(data) -> str:
    """Indented UTF-8 JSON text of ``data`` (:func:`jsonable`; NaN/inf as null)."""
    return json.dumps(jsonable(data), indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def write_json(path, data):
    """Write ``data`` atomically as indented UTF-8 JSON (:func:`json_text`: numpy
    values converted, NaN/inf as null)."""
    atomic_write_text(path, json_text(data))


# typed getters ---------------------------------------------------------------------
_MISSING = object()


def get(doc: JsonDoc, obj, key, kind, *path, default=_MISSING):
    """Value ``obj[key]`` checked to be of ``kind``: "number", "posnumber", "int",
    "posint", "str", "vec3", "vec2", "dict", "list", "bool" (errors name the key path)."""
    full = path + (key,)
    if not isinstance(obj, dict) or key not in obj:
        if default is not _MISSING:
            return default
        raise doc.error(f"missing key '{key}'", *full)
    v = obj[key]
    return check(doc, v, kind, *full)


def check(doc, v, kind, *full):
    def num_ok(x):
        return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)

    if kind in ("number", "posnumber", "nonnegnumber"):
        if not num_ok(v):
            raise doc.error(f"{v!r} is not a number", *full)
        if kind == "posnumber" and not v > 0:
            raise doc.error(f"must be positive, got {v!r}", *full)
        if kind == "nonnegnumber" and v < 0:
            raise doc.error(f"must not be negative, got {v!r}", *full)
        return float(v)
    if kind in ("int", "posint"):
        if not (num_ok(v) and float(v).is_integer()):
            raise doc.error(f"{v!r} is not an integer", *full)
        if kind == "posint" and not v > 0:
            raise doc.error(f"must be a positive integer, got {v!r}", *full)
        return int(v)
    if kind == "str":
        if not isinstance(v, str) or not v.strip():
            raise doc.error(f"{v!r} is not a non-empty string", *full)
        return v
    if kind in ("vec3", "vec2"):
        n = 3 if kind == "vec3" else 2
        if not (isinstance(v, list) and len(v) == n and all(num_ok(x) for x in v)):
            raise doc.error(f"{v!r} is not a list of {n} numbers", *full)
        return [float(x) for x in v]
    if kind == "dict":
        if not isinstance(v, dict):
            raise doc.error(f"expected an object {{...}}, got {type(v).__name__}", *full)
        return v
    if kind == "list":
        if not isinstance(v, list):
            raise doc.error(f"expected a list [...], got {type(v).__name__}", *full)
        return v
    if kind == "bool":
        if not isinstance(v, bool):
            raise doc.error(f"{v!r} is not true/false", *full)
        return v
    raise ValueError(kind)


def check_format(doc: JsonDoc, expected: str):
    """The document's "format" key must be ``expected`` (e.g. "threeline-camera/1")."""
    if not isinstance(doc.data, dict):
        raise doc.error(f"expected a JSON object with \"format\": \"{expected}\"")
    fmt = doc.data.get("format")
    if fmt is None:
        raise doc.error(f"missing key 'format' (expected \"{expected}\")")
    if fmt != expected:
        raise doc.error(f"format {fmt!r} is not {expected!r}", "format")


def resolve(doc: JsonDoc, rel):
    """Absolute path of ``rel`` relative to the JSON file (docs/formats.md: relative to the file
    that names it)."""
    return os.path.normpath(os.path.join(doc.folder, os.path.expanduser(rel)))
