"""Hypothesis strategies that break one thing in a valid YAML document: one value
replaced by one of a kind no key of ours accepts there, or one unknown key added.
Each mutation says which key it touched, so a property test can ask that the
loader's one-line error names it."""
from __future__ import annotations

import copy
from typing import Any

from hypothesis import strategies as st

UNKNOWN_KEY = "zz_not_a_key"


def _paths(doc: Any, prefix: tuple = (), skip: frozenset[str] = frozenset()) -> list[tuple]:
    """Every path (tuple of keys and list indices) into doc, leaves and inner nodes."""
    out = []
    if isinstance(doc, dict):
        for key, value in doc.items():
            if key in skip:
                continue
            out.append(prefix + (key,))
            out.extend(_paths(value, prefix + (key,), skip))
    elif isinstance(doc, list):
        for index, value in enumerate(doc):
            out.append(prefix + (index,))
            out.extend(_paths(value, prefix + (index,), skip))
    return out


def _get(doc: Any, path: tuple) -> Any:
    for part in path:
        doc = doc[part]
    return doc


def named_key(path: tuple) -> str:
    """The key a message must name for a change at `path`: its last mapping key."""
    return next(str(part) for part in reversed(path) if isinstance(part, str))


def _wrong_value(value: Any) -> Any:
    """A value of a kind that no key of ours accepts where `value` was."""
    if isinstance(value, dict):
        return "not a mapping"
    if isinstance(value, list):
        return {UNKNOWN_KEY: 1}
    return {UNKNOWN_KEY: [1]}


@st.composite
def broken(draw, doc: Any, skip: frozenset[str] = frozenset()) -> tuple[Any, str]:
    """(a copy of doc with one thing broken, the key its error must name)."""
    paths = [p for p in _paths(doc, skip=skip) if any(isinstance(part, str) for part in p)]
    mapping_paths = [()] + [p for p in paths if isinstance(_get(doc, p), dict)]
    out = copy.deepcopy(doc)
    if draw(st.booleans()):
        path = draw(st.sampled_from(mapping_paths))
        _get(out, path)[UNKNOWN_KEY] = 1
        return out, UNKNOWN_KEY
    path = draw(st.sampled_from(paths))
    parent = _get(out, path[:-1])
    parent[path[-1]] = _wrong_value(parent[path[-1]])
    return out, named_key(path)


def assert_refused(load, error_type: type[Exception], source: str, key: str | None = None) -> str:
    """`load()` must raise `error_type` with one line that names `source` (and `key`)."""
    import pytest
    with pytest.raises(error_type) as info:
        load()
    message = str(info.value)
    assert "\n" not in message and source in message, message
    assert key is None or key in message, (key, message)
    return message
