"""The YAML reader of scenario files: libyaml, YAML 1.2 floats, no duplicate keys, no bombs.

* libyaml's C parser when PyYAML was built with it (the wheels are); resolution and
  construction stay in Python, so the YAML 1.2 float resolver and the duplicate-key check
  apply to both parsers.
* Aliases may add at most :data:`MAX_ALIAS_EXPANSION` nodes when expanded (the "billion
  laughs" is refused before anything is constructed); recursive aliases are refused.
* Long flow sequences of plain numbers (``xy: [[0.5, 1], ...]``, what tools write for point
  lists) and long block sequences of flat number lists (``xy:`` then one ``- [0.5, 1]`` per
  line, what ``yaml.safe_dump(default_flow_style=None)`` writes) are read by the JSON parser:
  for those the two grammars give the same values (:func:`_json_spans`), and composing one
  YAML node per number is what makes big files slow.
"""

from __future__ import annotations

import json
import re
import secrets
from typing import Any

import yaml

__all__ = ["MAX_ALIAS_EXPANSION", "AliasError", "load_yaml"]

_FLOAT_TAG = "tag:yaml.org,2002:float"


#: Most nodes that aliases may add to a YAML document when expanded (an alias bomb refused).
MAX_ALIAS_EXPANSION = 1_000_000

# libyaml's C parser when PyYAML was built with it (the wheels are): 10-30x faster than the
# pure-Python one. Resolution and construction stay in Python, so the YAML 1.2 float resolver
# and the duplicate-key check below apply to both.
_BaseLoader: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _children(node: Any) -> list[Any]:
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def _check_alias_expansion(root: Any) -> None:
    """Refuse a node graph whose aliases expand it by more than :data:`MAX_ALIAS_EXPANSION`.

    Aliases make the composed document a DAG: ``n`` written nodes can stand for ``10^n``
    (the "billion laughs"); the size of the tree it unfolds to is counted here, once per
    node, before anything is constructed. A recursive alias (a node inside itself) is refused.
    """
    sizes: dict[int, int] = {}
    open_nodes: set[int] = set()
    stack: list[tuple[Any, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        k = id(node)
        if done:
            open_nodes.discard(k)
            sizes[k] = 1 + sum(sizes[id(c)] for c in _children(node))
            continue
        if k in sizes:
            continue
        if k in open_nodes:
            mark = node.start_mark
            msg = f"a recursive alias at line {mark.line + 1} (a node that contains itself)"
            raise AliasError(msg)
        open_nodes.add(k)
        stack.append((node, True))
        stack.extend((c, False) for c in _children(node) if id(c) not in sizes)
    extra = sizes[id(root)] - len(sizes)
    if extra > MAX_ALIAS_EXPANSION:
        msg = (
            f"aliases expand the document by {extra:.3g} nodes, more than the limit of "
            f"{MAX_ALIAS_EXPANSION} (an alias bomb?); write the repeated parts out"
        )
        raise AliasError(msg)


class AliasError(Exception):
    """The document's aliases are refused (a bomb or a recursion)."""


class _Loader(_BaseLoader):  # type: ignore[misc]  # yaml has no type stubs here
    """Safe YAML loader with YAML 1.2 floats (``1e-3`` is a number) and no duplicate keys."""

    def get_single_data(self) -> Any:
        node = self.get_single_node()
        if node is None:
            return None
        if self._aliases_possible:
            _check_alias_expansion(node)
        return self.construct_document(node)

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                duplicate = key in seen
                seen.add(key)
            except TypeError:
                continue  # an unhashable key; the base constructor reports it
            if duplicate:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping",
                    node.start_mark,
                    f"found duplicate key {key!r}",
                    key_node.start_mark,
                )
        # Named, not super(): benchmarks/bench_load.py reuses these methods on the
        # pure-Python SafeLoader to measure the libyaml gain.
        mapping: dict[Any, Any] = yaml.constructor.SafeConstructor.construct_mapping(
            self, node, deep=deep
        )
        return mapping


# PyYAML implements YAML 1.1, where "1e-3" (no dot) is a string; scenario files are written by
# people who expect it to be a number, so the float resolver is replaced by a YAML 1.2 one.
_Loader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != _FLOAT_TAG]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader._aliases_possible = True
_Loader.add_implicit_resolver(
    _FLOAT_TAG,
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
        |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)



#: Shortest flow sequence handed to the JSON parser (characters); short ones gain nothing.
JSON_MIN_CHARS = 2000
_NUMERIC_RUN = re.compile(r"\[[\[\]0-9.,eE+\-\s]{%d,}" % JSON_MIN_CHARS)  # noqa: UP031
_BRACKET = re.compile(r"[\[\]]")
_TAG_PREFIX = "!persimon-json-"


#: Fewest ``- [x, y]`` lines of a block sequence handed to the JSON parser.
JSON_MIN_LINES = 50
_FLAT = r"- \[[0-9.,eE+\- ]*\] *(?:\n|\Z)"
# A plain key alone on its line, then >= JSON_MIN_LINES block entries that are each one flat
# flow sequence of number characters, all at one indentation (at least the key's).
_BLOCK_RUN = re.compile(
    r"^(?P<ki> *)[A-Za-z_][A-Za-z0-9_-]*:(?P<rest> *\n)(?P<di> *)" + _FLAT
    + r"(?:(?P=di)" + _FLAT + r"){%d,}" % (JSON_MIN_LINES - 1),  # noqa: UP031
    re.M,
)
_CONTENT_LINE = re.compile(r"^( *)[^ \n#]", re.M)


def _block_spans(text: str) -> list[tuple[int, int, list[Any], str]]:
    """Block sequences of flat number lists that JSON can read (see :func:`_json_spans`).

    ``key:`` then lines ``- [numbers]``: the YAML value of ``key`` is the list of those
    lists. It is replaced from after the colon to the end of the last entry, so the key and
    every other line keep their place. Only taken when the sequence ends there: the next line
    with content (not blank, not a comment) is indented no more than the key, or there is
    none; anything else (a YAML error, more entries of another form) is left to YAML.
    """
    spans: list[tuple[int, int, list[Any], str]] = []
    for m in _BLOCK_RUN.finditer(text):
        if len(m.group("di")) < len(m.group("ki")):
            continue
        nxt = _CONTENT_LINE.search(text, m.end())
        if nxt is not None and len(nxt.group(1)) > len(m.group("ki")):
            continue
        if nxt is not None and len(nxt.group(1)) == len(m.group("di")) and \
                text.startswith("-", nxt.end(1)):
            continue  # the same sequence goes on with other entries
        start, end = m.start("rest"), m.end()
        # Every entry is `di` + "- [...]" on its own line (the pattern): drop each entry's
        # dash and join the lists with commas; the rest is whitespace JSON skips.
        di = m.group("di")
        body = text[m.end("rest") + len(di) + 2:end].replace(f"\n{di}- ", f",\n{di}")
        try:
            value = json.loads(f"[{body}]")
        except ValueError:
            continue
        spans.append((start, end, value, " "))
    return spans


def _json_spans(text: str) -> list[tuple[int, int, list[Any], str]]:
    """Number lists that JSON can read: ``(start, end, value, lead)``.

    Block sequences of flat lists (:func:`_block_spans`, ``lead`` ``" "``: the placeholder
    follows a colon) and flow sequences of plain numbers (``lead`` ``""``), which do not
    overlap.

    A run of ``[ ] digits . , e E + - whitespace`` that is a balanced sequence and valid JSON
    is a YAML flow sequence of ints and floats with the same values under YAML 1.2's core
    schema (JSON's number grammar is a subset of its int and float forms, both give Python
    int / float, ``1e400`` is inf in both). Anything JSON refuses (``.5``, ``1_000``, a
    trailing comma) is left to the YAML parser.
    """
    blocks = _block_spans(text)
    spans: list[tuple[int, int, list[Any], str]] = []
    for m in _NUMERIC_RUN.finditer(text):
        start = m.start()
        if spans and start < spans[-1][1]:
            continue
        if any(b0 <= start < b1 for b0, b1, _, _ in blocks):
            continue
        line = text[text.rfind("\n", 0, start) + 1:start]
        if any(c in line for c in "\"'#|>"):
            continue  # maybe inside a string or a comment on this line
        depth, end = 0, -1
        for b in _BRACKET.finditer(text, start, m.end()):
            depth += 1 if b.group() == "[" else -1
            if depth == 0:
                end = b.end()
                break
        if end < 0 or end - start < JSON_MIN_CHARS:
            continue
        try:
            value = json.loads(text[start:end])
        except ValueError:
            continue
        if any(start < b1 and b0 < end for b0, b1, _, _ in blocks):
            continue
        spans.append((start, end, value, ""))
    return sorted(spans + blocks, key=lambda span: span[0])


def _json_constructor(loader: Any, suffix: str, node: Any) -> Any:
    if suffix != loader._json_token:
        raise yaml.constructor.ConstructorError(
            None, None, f"could not determine a constructor for the tag {node.tag!r}",
            node.start_mark,
        )
    loader._json_used += 1
    return loader._json_values[int(loader.construct_scalar(node))]


_Loader.add_multi_constructor(_TAG_PREFIX, _json_constructor)


def _load(text: str, values: list[Any], token: str) -> tuple[Any, int]:
    loader = _Loader(text)
    # Without an anchor there is no alias: skip the expansion count (it costs a pass).
    loader._aliases_possible = "&" in text
    loader._json_values, loader._json_token, loader._json_used = values, token, 0
    try:
        return loader.get_single_data(), loader._json_used
    finally:
        loader.dispose()


def load_yaml(text: str) -> Any:
    """Parse one YAML document of a scenario file (see the module docstring).

    Raises ``yaml.YAMLError`` for syntax errors and duplicate keys (with their marks) and
    :class:`AliasError` for refused aliases.
    """
    spans = _json_spans(text)
    if spans:
        token = secrets.token_hex(8)
        parts, values, at = [], [], 0
        for k, (start, end, value, lead) in enumerate(spans):
            # Same number of lines, so that later marks (error messages) keep their line.
            parts += [text[at:start], f"{lead}{_TAG_PREFIX}{token} {k}",
                      "\n" * text.count("\n", start, end)]
            values.append(value)
            at = end
        parts.append(text[at:])
        try:
            data, used = _load("".join(parts), values, token)
        except yaml.YAMLError:
            used = -1  # report the error on the file as written
        if used == len(spans):
            return data
        # A placeholder landed in a string or a comment: read the file as written.
    return _load(text, [], "")[0]
