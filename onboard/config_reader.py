"""The one reader of YAML configuration: a mapping in, typed and frozen
dataclasses out, or one line that names the file, the key path and what was
expected (``boat.yaml: control.heading.kp: expected a number > 0, got -1``).

Each room declares its own config dataclasses next to the code that uses them,
with defaults and bounds on the fields (`setting`); `read_dataclass` reads any of
them from a `Section`. The field's type says how its value is read:

    bool                          true or false
    int                           an integer (bounds: ge, le)
    float                         a finite number, stored as float (bounds: gt, ge, lt, le)
    str                           a non-empty string (choices: one of them)
    tuple[str, ...]               a list of non-empty strings (may be empty)
    tuple[float, float]           a pair [a, b]            (metadata what="...")
    tuple[tuple[float, float], ...]  a list of pairs (metadata what="...", min_items)
    a dataclass                   a sub-section, read the same way
    dict                          a mapping, its values as they are
    X | None = setting(None)      optional: None when left out, else read as X

A field without a default is required; one whose default is None may be left
out (or null). Unknown keys are errors with a
suggestion, so a typo never falls back to a default. Checks that involve
several fields live in the dataclass's ``__post_init__``: a `FieldError` there
(or a ValueError whose message starts with a field name) becomes the one-line
error at that field.

Below the dataclasses, the files themselves: `read_text_file` (missing, a
folder, unreadable, not UTF-8: one line), `parse_yaml_text` (the one YAML parser:
a key given twice is refused with its line and column) and `read_yaml_document`
(both, raising a loader's own error class). Every loader of the boat and of the
simulator reads its file through them, so they sit with the reader they all
import rather than in a module of their own; together it is about 400 lines.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import types
import typing
from pathlib import Path
from typing import Any

import yaml


class ConfigError(Exception):
    """A configuration problem; str(error) is the one-line message for the user."""


class FieldError(ValueError):
    """Raised by a config dataclass's checks: `key` is the field (or `field[i]`)."""

    def __init__(self, key: str, what: str):
        super().__init__(f"{key}: {what}")
        self.key = key
        self.what = what


def setting(default: Any = dataclasses.MISSING, *, gt: float | None = None, ge: float | None = None,
            lt: float | None = None, le: float | None = None, choices: tuple[str, ...] | None = None,
            what: str | None = None, min_items: int | None = None) -> Any:
    """A config field with its default and the bounds the reader checks."""
    metadata = {k: v for k, v in dict(gt=gt, ge=ge, lt=lt, le=le, choices=choices, what=what,
                                      min_items=min_items).items() if v is not None}
    return dataclasses.field(default=default, metadata=metadata)


def show(value: Any) -> str:
    """A value as a user wrote it, cut short."""
    text = repr(value)
    if isinstance(value, (dict, list)) and len(text) > 40:
        return text[:37] + "..."
    return text


def bounds_text(*, gt=None, ge=None, le=None, lt=None) -> str:
    parts = []
    if gt is not None:
        parts.append(f"> {gt:g}")
    if ge is not None:
        parts.append(f">= {ge:g}")
    if lt is not None:
        parts.append(f"< {lt:g}")
    if le is not None:
        parts.append(f"<= {le:g}")
    return (" " + " and ".join(parts)) if parts else ""


def check_number(value: Any, error, *, gt=None, ge=None, le=None, lt=None) -> float:
    """A finite number within the bounds, as float; else error(what) is raised."""
    bounds = bounds_text(gt=gt, ge=ge, le=le, lt=lt)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise error(f"expected a number{bounds}, got {show(value)}")
    value = float(value)
    if ((gt is not None and not value > gt) or (ge is not None and not value >= ge)
            or (lt is not None and not value < lt) or (le is not None and not value <= le)):
        raise error(f"expected a number{bounds}, got {value:g}")
    return value


class Section:
    """A mapping at a key path; takes keys off it and complains precisely."""

    def __init__(self, file: str, path: str, data: Any, parent: "Section | None" = None, name: str = ""):
        self.file = file
        self.path = path
        self.parent = parent
        self.name = name
        self.absent = data is None     # the section was not in the file at all
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise self.error_at(path, f"expected a mapping (key: value lines), got {show(data)}")
        self.data = dict(data)
        self.used: set[str] = set()

    # ------------------------------------------------------------------ errors
    def key_path(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def error_at(self, key_path: str, what: str) -> ConfigError:
        where = f" {key_path}:" if key_path else ""
        return ConfigError(f"{self.file}:{where} {what}")

    def error(self, key: str, what: str) -> ConfigError:
        return self.error_at(self.key_path(key), what)

    def _typo_hint(self, key: str) -> str:
        """A required key is missing: is it there under a misspelt name (here, or a
        misspelt name of this whole section in the parent)?"""
        close = difflib.get_close_matches(key, [str(k) for k in self.data if k not in self.used], n=1)
        if close:
            return f"; is '{close[0]}' a typo for '{key}'?"
        if self.absent and self.parent is not None:
            unused = [str(k) for k in self.parent.data if k not in self.parent.used and k != self.name]
            close = difflib.get_close_matches(self.name, unused, n=1)
            if close:
                return f"; is '{self.parent.key_path(close[0])}' a typo for '{self.path}'?"
        return ""

    # ------------------------------------------------------------------ values
    def has(self, key: str) -> bool:
        return self.data.get(key) is not None

    def raw(self, key: str, default: Any = ..., required: bool = False) -> Any:
        self.used.add(key)
        if key in self.data and self.data[key] is not None:
            return self.data[key]
        if required or default is ...:
            raise self.error(key, "missing (required)" + self._typo_hint(key))
        return default

    def number(self, key: str, default: Any = ..., *, gt: float | None = None,
               ge: float | None = None, le: float | None = None, lt: float | None = None) -> float:
        value = self.raw(key, default)
        return check_number(value, lambda what: self.error(key, what), gt=gt, ge=ge, le=le, lt=lt)

    def integer(self, key: str, default: Any = ..., *, ge: int | None = None, le: int | None = None) -> int:
        value = self.raw(key, default)
        bounds = bounds_text(ge=ge, le=le)
        if (isinstance(value, bool) or not isinstance(value, int)
                or (ge is not None and value < ge) or (le is not None and value > le)):
            raise self.error(key, f"expected an integer{bounds}, got {show(value)}")
        return value

    def boolean(self, key: str, default: Any = ...) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise self.error(key, f"expected true or false, got {show(value)}")
        return value

    def text(self, key: str, default: Any = ...) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str) or not value.strip():
            raise self.error(key, f"expected a non-empty string, got {show(value)}")
        return value

    def choice(self, key: str, choices: tuple[str, ...], default: Any = ...) -> str:
        value = self.raw(key, default)
        if value not in choices:
            raise self.error(key, f"expected one of {', '.join(choices)}, got {show(value)}")
        return value

    def texts(self, key: str, default: Any = ...) -> tuple[str, ...]:
        value = self.raw(key, default)
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) and v.strip() for v in value):
            raise self.error(key, f"expected a list of non-empty strings, got {show(value)}")
        return tuple(value)

    def pair(self, key: str, default: Any = ..., what: str = "a, b") -> tuple[float, float]:
        value = self.raw(key, default)
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise self.error(key, f"expected a pair [{what}], got {show(value)}")
        return tuple(check_number(v, lambda w: self.error(key, w)) for v in value)

    def pairs(self, key: str, default: Any = ..., *, min_items: int = 1,
              what: str = "a, b") -> tuple[tuple[float, float], ...]:
        value = self.raw(key, default)
        if not isinstance(value, (list, tuple)) or len(value) < min_items:
            raise self.error(key, f"expected a list of at least {min_items} [{what}] pairs, got {show(value)}")
        points = []
        for i, item in enumerate(value):
            where = f"{self.key_path(key)}[{i}]"
            if not isinstance(item, (list, tuple)) or len(item) != 2:
                raise self.error_at(where, f"expected a pair [{what}], got {show(item)}")
            points.append(tuple(check_number(v, lambda w, where=where: self.error_at(where, w)) for v in item))
        return tuple(points)

    def section(self, key: str) -> "Section":
        self.used.add(key)
        return Section(self.file, self.key_path(key), self.data.get(key), parent=self, name=key)

    def forbid(self, keys, why: str) -> None:
        """Keys that belong to another variant of this section (e.g. another mission type)."""
        for key in keys:
            if key in self.data:
                raise self.error(key, why)

    def finish(self) -> None:
        """Unknown keys are errors: a typo must not silently fall back to a default."""
        unknown = [k for k in self.data if k not in self.used]
        if unknown:
            key = unknown[0]
            hint = difflib.get_close_matches(str(key), sorted(self.used), n=1)
            known = f"did you mean '{hint[0]}'?" if hint else f"known keys: {', '.join(sorted(self.used))}"
            raise self.error(str(key), f"unknown key ({known})")


# --------------------------------------------------------------------------- dataclasses


def _is_pair(tp) -> bool:
    return typing.get_origin(tp) is tuple and typing.get_args(tp) == (float, float)


def _is_text_list(tp) -> bool:
    return typing.get_origin(tp) is tuple and typing.get_args(tp) == (str, Ellipsis)


def _is_pair_list(tp) -> bool:
    args = typing.get_args(tp)
    return typing.get_origin(tp) is tuple and len(args) == 2 and args[1] is Ellipsis and _is_pair(args[0])


def _strip_optional(tp):
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    if typing.get_origin(tp) in (typing.Union, types.UnionType) and len(args) == 1:
        return args[0]
    return tp


def _read_field(s: Section, fl: dataclasses.Field, tp, default: Any) -> Any:
    m = fl.metadata
    key = fl.name
    if default is None and not s.has(key):
        s.used.add(key)             # an optional field (`X | None = setting(None)`) left out
        return None
    tp = _strip_optional(tp)
    if dataclasses.is_dataclass(tp):
        if key in s.data:
            return read_dataclass(s.section(key), tp)
        s.used.add(key)
        return default
    if tp is bool:
        return s.boolean(key, default)
    if tp is int:
        return s.integer(key, default, ge=m.get("ge"), le=m.get("le"))
    if tp is float:
        return s.number(key, default, gt=m.get("gt"), ge=m.get("ge"), lt=m.get("lt"), le=m.get("le"))
    if tp is str:
        if "choices" in m:
            return s.choice(key, m["choices"], default)
        return s.text(key, default)
    if _is_pair(tp):
        return s.pair(key, default, what=m.get("what", "a, b"))
    if _is_text_list(tp):
        return s.texts(key, default)
    if _is_pair_list(tp):
        return s.pairs(key, default, min_items=m.get("min_items", 1), what=m.get("what", "a, b"))
    if typing.get_origin(tp) is dict or tp is dict:
        if key not in s.data:
            s.used.add(key)
            return default
        table = s.section(key)
        value = {str(k): table.raw(k) for k in list(table.data)}
        return value
    return s.raw(key, default)


def read_dataclass(s: Section, cls, defaults: dict[str, Any] | None = None, skip: tuple[str, ...] = ()) -> Any:
    """An instance of the config dataclass `cls` from section `s` (module doc).
    `defaults` replaces field defaults that depend on other sections (the boat id,
    the autopilot url); `skip` leaves fields to the caller (they keep their default)."""
    hints = typing.get_type_hints(cls)
    defaults = defaults or {}
    values: dict[str, Any] = {}
    for fl in dataclasses.fields(cls):
        if fl.name in skip or not fl.init:
            continue
        if fl.name in defaults:
            default = defaults[fl.name]
        elif fl.default is not dataclasses.MISSING:
            default = fl.default
        elif fl.default_factory is not dataclasses.MISSING:
            default = fl.default_factory()
        else:
            default = ...
        values[fl.name] = _read_field(s, fl, hints[fl.name], default)
    s.finish()
    return build(s, cls, values)


def build(s: Section, cls, values: dict[str, Any]) -> Any:
    """cls(**values), its checks' errors turned into this section's one-line errors."""
    try:
        return cls(**values)
    except FieldError as exc:
        if "[" in exc.key:
            raise s.error_at(s.key_path(exc.key), exc.what) from None
        raise s.error(exc.key, exc.what) from None
    except (ValueError, TypeError) as exc:
        message = str(exc)
        name, sep, what = message.partition(": ")
        if sep and name.split(".")[0].split("[")[0] in {f.name for f in dataclasses.fields(cls)}:
            raise s.error(name, what) from None
        raise s.error_at(s.path, message) from None


# --------------------------------------------------------------------------- files


class FileTextError(ValueError):
    """One-line reason a text file cannot be read (missing, a folder, unreadable, not UTF-8)."""


def read_text_file(path: str | Path, kind: str = "YAML file") -> str:
    """A file's text; FileTextError naming the file when it is missing, a folder,
    unreadable, or not UTF-8 (a binary or latin-1 file). Every loader of config,
    scenarios, campaigns, shapes, boat models and gains reads through here."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise FileTextError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise FileTextError(f"{path}: is a folder, expected a {kind}") from None
    except OSError as exc:
        raise FileTextError(f"{path}: cannot read ({exc.strerror or exc})") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FileTextError(f"{path}: not UTF-8 text (byte {exc.start}: {raw[exc.start:exc.start + 1]!r}); "
                            f"expected a {kind} saved as UTF-8") from None


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses a mapping key given twice: plain YAML keeps the last
    value silently, so a field file's second `speed_mps:` would win unnoticed."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: set = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    repeated = key in seen
                    seen.add(key)
                except TypeError:        # an unhashable key: the base class names it
                    continue
                if repeated:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"key {key!r} is given twice", key_node.start_mark)
        return super().construct_mapping(node, deep=deep)


def parse_yaml_text(text: str, path: str | Path) -> Any:
    """The YAML document in text (None when empty); ValueError with one line naming
    the file, the line and column and the parser's problem (a key given twice too)."""
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}, column {mark.column + 1}:" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ValueError(f"{path}:{where} not valid YAML ({problem})") from None


def read_yaml_document(path: str | Path, kind: str, error: type[Exception]) -> Any:
    """A YAML file's document (None when the file is empty), for a loader whose
    errors are `error`: the file's problem (read_text_file) or the parser's, each
    naming the file."""
    try:
        text = read_text_file(path, kind)
    except FileTextError as exc:
        raise error(str(exc)) from None
    try:
        return parse_yaml_text(text, path)
    except ValueError as exc:
        raise error(str(exc)) from None


def read_yaml_file(path: str | Path, what: str = "at least boat_id and mission") -> Any:
    """A YAML file's document; ConfigError (one line) when it cannot be read or
    parsed, is not UTF-8 text, or is empty."""
    path = Path(path)
    data = read_yaml_document(path, "YAML file", ConfigError)
    if data is None:
        raise ConfigError(f"{path}: file is empty (expected {what})")
    return data
