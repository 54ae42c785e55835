"""The committed generated files are what the derivation prints now."""

import math

import numpy as np
import pytest

from pad_design import _equations
from pad_design.symbolic.codegen import ARG_NAMES, generate_module, generated_functions
from pad_design.symbolic.regenerate import DERIVATION_DOC, EQUATIONS_MODULE, RENDERED
from pad_design.symbolic.report import render


def test_equations_module_is_not_stale():
    assert EQUATIONS_MODULE.read_text("utf-8") == generate_module(), (
        "pad_design/_equations.py is stale: run python -m pad_design.regenerate"
    )


def test_core_sources_are_not_stale():
    """The simulator core's printed C (equations, layout, the firmware's step) is what the
    derivation, the layout and the firmware templates print now."""
    from pad_design.regenerate import core_sources

    for path, text in core_sources().items():
        assert path.read_text("utf-8") == text, (
            f"{path.name} is stale: run python -m pad_design.regenerate"
        )


def test_derivation_document_is_not_stale():
    assert DERIVATION_DOC.read_text("utf-8") == render("markdown"), (
        "derivations/equations.md is stale: run python -m pad_design.regenerate"
    )


@pytest.mark.parametrize("fmt", sorted(RENDERED))
def test_committed_renderings_that_derive_prints_are_not_stale(fmt):
    """``pad-design derive`` prints these without sympy; they are what sympy derives now."""
    assert RENDERED[fmt].read_text("utf-8") == render(fmt), (
        f"{RENDERED[fmt].name} is stale: run python -m pad_design.regenerate"
    )


@pytest.mark.parametrize("fn", generated_functions(), ids=lambda f: f.name)
def test_generated_code_evaluates_like_the_expression(fn):
    """Independent of the text: lambdify the expression and compare numbers at random points."""
    import sympy as sp

    from pad_design.symbolic.codegen import _sym

    rng = np.random.default_rng(0)
    values = {a: rng.uniform(0.5, 2.0, 5) for a in fn.args}
    symbols = [_sym(a) for a in fn.args]
    ref = sp.lambdify(symbols, list(fn.exprs), "numpy")(*values.values())
    got = getattr(_equations, fn.name)(
        **{ARG_NAMES.get(a, a.lower()): v for a, v in values.items()}
    )
    got = got if isinstance(got, tuple) else (got,)
    for r, g in zip(ref, got, strict=True):
        np.testing.assert_allclose(g, np.broadcast_to(r, np.shape(g)), rtol=1e-12)


def test_dq_transform_round_trip():
    v_d, v_q, alpha = 10.0, 30.0, 1.234
    v_x, v_y = _equations.dq_to_xy(v_d, v_q, alpha)
    assert np.allclose(_equations.xy_to_dq(v_x, v_y, alpha), (v_d, v_q))
    # the d axis is the ring direction: V_d = n·V (projection used in (6a))
    assert v_x * math.cos(alpha) + v_y * math.sin(alpha) == pytest.approx(v_d)
