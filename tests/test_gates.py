"""--fail-if expressions: grammar, keys, nulls."""

import re

import pytest

from uvtool.errors import BadExpression
from uvtool.metrics.gates import parse_gate

REPORT = {
    "distortion": {"stretch_l2": 1.2, "conformal": {"p99": None}},
    "injectivity": {"flipped_faces": 0, "bijective": True},
    "texels": {"clashes_per_mip": [0, 3]},
}


@pytest.mark.parametrize("expr, violated", [
    ("distortion.stretch_l2 > 1.1", True),
    ("distortion.stretch_l2 > 1.1 and injectivity.flipped_faces > 0", False),
    ("distortion.stretch_l2 > 1.3 or injectivity.flipped_faces >= 0", True),
    ("not (injectivity.bijective == true)", False),
    ("texels.clashes_per_mip[1] != 0", True),
    ("1.2 <= distortion.stretch_l2", True),
    ("distortion.stretch_l2 < 1e-3", False),
    ("distortion.conformal.p99 > 2", True),  # null: cannot be checked, so the gate fails
])
def test_evaluation(expr, violated):
    assert parse_gate(expr).evaluate(REPORT)[0] is violated


def test_reasons_name_the_value():
    _, reasons = parse_gate("distortion.stretch_l2 > 1.1").evaluate(REPORT)
    assert reasons == ["distortion.stretch_l2 > 1.1 (value 1.2)"]
    _, reasons = parse_gate("distortion.conformal.p99 > 2").evaluate(REPORT)
    assert "null" in reasons[0]


@pytest.mark.parametrize("expr, message", [
    ("distortion.nope > 1", "no key 'distortion.nope'"),
    ("distortion > 1", "section"),
    ("texels.clashes_per_mip[9] > 0", "no element 9"),
    ("distortion.stretch_l2 >", "ends early"),
    ("distortion.stretch_l2 1", "expected a comparison"),
    ("(distortion.stretch_l2 > 1", "missing ')'"),
    ("distortion.stretch_l2 > 1 ;", "cannot read"),
])
def test_bad_expressions(expr, message):
    with pytest.raises(BadExpression, match=re.escape(message)):
        parse_gate(expr).evaluate(REPORT)


@pytest.mark.parametrize("expr, ok", [
    ("distortion.stretch_l2 > 1", True), ("texels.clashes_per_mip[2] > 0", True),
    ("distortion.strech_l2 > 1", False), ("texels > 1", False), ("mesh.faces[0] > 1", False),
])
def test_keys_are_checked_against_the_schema(expr, ok):
    from uvtool.schemas import load_schema

    gate = parse_gate(expr)
    if ok:
        gate.check_keys(load_schema("report"))
    else:
        with pytest.raises(BadExpression):
            gate.check_keys(load_schema("report"))
