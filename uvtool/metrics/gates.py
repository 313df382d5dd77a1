"""Quality gates: ``--fail-if`` expressions evaluated against a JSON report.

Grammar (whitespace-separated, case-sensitive)::

    expr    := and ("or" and)*
    and     := not ("and" not)*
    not     := "not" not | "(" expr ")" | compare
    compare := value OP value          OP: < <= > >= == !=
    value   := KEY | NUMBER | true | false
    KEY     := name ("." name | "[" INDEX "]")*     e.g. texels.clashes_per_mip[3]

A key must exist in the report. A comparison involving a ``null`` value (a
metric that is undefined for this mesh, such as stretch when every face is
degenerate) cannot be checked, so the gate counts as violated.
"""

from __future__ import annotations

import json
import operator
import re
from dataclasses import dataclass

from ..errors import BadExpression

__all__ = ["Gate", "parse_gate", "failed_gates"]

_TOKEN = re.compile(
    r"\s*(?:(?P<num>-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?|-?\.\d+(?:[eE][-+]?\d+)?)"
    r"|(?P<op><=|>=|==|!=|<|>)|(?P<paren>[()])|(?P<word>[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*|\[\d+\])*))"
)
_OPS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge, "==": operator.eq, "!=": operator.ne}


@dataclass(frozen=True)
class Gate:
    """A parsed ``--fail-if`` expression."""

    text: str
    tree: tuple

    def check_keys(self, schema: dict) -> None:
        """Raise BadExpression if a key is not a value in the report's JSON Schema,
        so a typo fails before any work is done."""
        for key in _keys(self.tree):
            node = schema
            for part in re.findall(r"[A-Za-z_][A-Za-z0-9_]*|\[\d+\]", key):
                if part.startswith("["):
                    if node.get("type") != "array":
                        raise BadExpression(f"gate: {key!r}: {part} indexes something that is not a list")
                    node = node["items"]
                    continue
                props = node.get("properties", {})
                if part not in props:
                    raise BadExpression(
                        f"gate: the report has no key {key!r} (at {part!r}; keys there: {', '.join(sorted(props))})"
                    )
                node = props[part]
            if node.get("type") in ("object", "array"):
                raise BadExpression(f"gate: {key!r} is a section, not a value")

    def evaluate(self, report: dict) -> tuple[bool, list[str]]:
        """``(violated, reasons)``: whether the expression holds for ``report``,
        and the comparisons that made it hold (or could not be checked)."""
        reasons: list[str] = []
        return bool(_eval(self.tree, report, reasons)), reasons


def parse_gate(text: str) -> Gate:
    """Parse an expression; raises BadExpression with the position of the problem."""
    tokens = _tokenize(text)
    pos, tree = _parse_or(tokens, 0, text)
    if pos != len(tokens):
        raise BadExpression(f"gate: unexpected '{tokens[pos][1]}' in {text!r}")
    return Gate(text, tree)


def _tokenize(text: str) -> list[tuple[str, str]]:
    out, i = [], 0
    while i < len(text):
        if text[i:].strip() == "":
            break
        mt = _TOKEN.match(text, i)
        if not mt or mt.end() == i:
            raise BadExpression(f"gate: cannot read {text[i:].strip()!r} in {text!r}")
        kind = mt.lastgroup
        out.append((kind, mt.group(kind)))
        i = mt.end()
    return out


def _binary(word, operand):
    """A parser for ``operand (word operand)*``, left-associative."""

    def parse(t, i, text):
        i, left = operand(t, i, text)
        while i < len(t) and t[i] == ("word", word):
            i, right = operand(t, i + 1, text)
            left = (word, left, right)
        return i, left

    return parse


def _parse_not(t, i, text):
    if i >= len(t):
        raise BadExpression(f"gate: expression ends early: {text!r}")
    if t[i] == ("word", "not"):
        i, inner = _parse_not(t, i + 1, text)
        return i, ("not", inner)
    if t[i] == ("paren", "("):
        i, inner = _parse_or(t, i + 1, text)
        if i >= len(t) or t[i] != ("paren", ")"):
            raise BadExpression(f"gate: missing ')' in {text!r}")
        return i + 1, inner
    i, left = _value(t, i, text)
    if i >= len(t) or t[i][0] != "op":
        raise BadExpression(f"gate: expected a comparison (< <= > >= == !=) after {left[1]!r} in {text!r}")
    op = t[i][1]
    i, right = _value(t, i + 1, text)
    return i, ("cmp", op, left, right)


_parse_and = _binary("and", _parse_not)
_parse_or = _binary("or", _parse_and)


def _value(t, i, text):
    if i >= len(t):
        raise BadExpression(f"gate: expression ends early: {text!r}")
    kind, tok = t[i]
    if kind == "num":
        return i + 1, ("lit", float(tok))
    if kind == "word" and tok in ("true", "false"):
        return i + 1, ("lit", tok == "true")
    if kind == "word" and tok not in ("and", "or", "not"):
        return i + 1, ("key", tok)
    raise BadExpression(f"gate: expected a report key or a number, got {tok!r} in {text!r}")


def _lookup(report: dict, key: str):
    node = report
    for part in re.findall(r"[A-Za-z_][A-Za-z0-9_]*|\[\d+\]", key):
        if part.startswith("["):
            k = int(part[1:-1])
            if not isinstance(node, list) or k >= len(node):
                raise BadExpression(f"gate: {key!r} has no element {k}")
            node = node[k]
        else:
            if not isinstance(node, dict) or part not in node:
                near = ", ".join(sorted(node)) if isinstance(node, dict) else "none"
                raise BadExpression(f"gate: the report has no key {key!r} (at {part!r}; keys there: {near})")
            node = node[part]
    if isinstance(node, (dict, list)):
        raise BadExpression(f"gate: {key!r} is a section, not a value")
    return node


def _eval(node, report, reasons):
    kind = node[0]
    if kind == "or":
        return _eval(node[1], report, reasons) or _eval(node[2], report, reasons)
    if kind == "and":
        return _eval(node[1], report, reasons) and _eval(node[2], report, reasons)
    if kind == "not":
        return not _eval(node[1], report, reasons)
    _, op, left, right = node
    a = left[1] if left[0] == "lit" else _lookup(report, left[1])
    b = right[1] if right[0] == "lit" else _lookup(report, right[1])
    label = f"{_label(left)} {op} {_label(right)}"
    if a is None or b is None:
        reasons.append(f"{label}: cannot be checked ({_label(left if a is None else right)} is null)")
        return True
    held = _OPS[op](a, b)
    if held:
        reasons.append(f"{label} (value {a!r})" if left[0] == "key" else f"{label} (value {b!r})")
    return held


def _keys(node):
    if node[0] in ("or", "and"):
        yield from _keys(node[1])
        yield from _keys(node[2])
    elif node[0] == "not":
        yield from _keys(node[1])
    else:
        for side in node[2:]:
            if side[0] == "key":
                yield side[1]


def _label(v) -> str:
    return v[1] if v[0] == "key" else json.dumps(v[1])


def failed_gates(gates: list[Gate], report: dict) -> list[str]:
    """One line for every gate that holds for ``report`` (empty: all pass)."""
    failed = []
    for gate in gates:
        violated, reasons = gate.evaluate(report)
        if violated:
            failed.append(f"{gate.text!r}: " + "; ".join(reasons))
    return failed
