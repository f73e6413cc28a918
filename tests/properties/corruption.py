"""Hypothesis strategies that corrupt a valid nested structure (dicts and lists of JSON-like
values): one leaf replaced by any JSON-like value, a key removed, or an unknown key added."""

from __future__ import annotations

import copy
import math

from hypothesis import strategies as st

JSON_LEAVES = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-10**12, max_value=10**12),
    # no subnormals: other tests in the same worker load -ffast-math libraries (flush-to-zero)
    st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=False), st.sampled_from([math.nan, math.inf, -1.0, 0.0, 1e9, -1e-9]),
    st.text(max_size=12), st.sampled_from(["", "../etc/passwd", "/etc/hostname", "nan", "on", "\x1b[2J", "${oc.env:HOME}"]),
)
JSON_VALUES = st.recursive(JSON_LEAVES, lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)), max_leaves=8)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


def _get(node, path):
    for p in path:
        node = node[p]
    return node


@st.composite
def corrupted(draw, valid):
    """``valid`` (a dict) with one corruption; ``valid`` itself is never changed."""
    doc = copy.deepcopy(valid)
    paths = [p for p in _paths(doc) if p]
    path = draw(st.sampled_from(paths))
    parent = _get(doc, path[:-1])
    op = draw(st.sampled_from(["replace", "replace", "replace", "delete", "add"]))
    if op == "replace":
        parent[path[-1]] = draw(JSON_VALUES)
    elif op == "delete":
        if isinstance(parent, dict):
            del parent[path[-1]]
        else:
            parent.pop(path[-1])
    else:
        target = _get(doc, path) if isinstance(_get(doc, path), dict) else parent
        if isinstance(target, dict):
            target[draw(st.text(min_size=1, max_size=8))] = draw(JSON_VALUES)
        else:
            target.append(draw(JSON_VALUES))
    return doc
