"""Averaged-system eigenvalues (sympy Lie brackets) against the paper's tab:eigenvalues."""

import numpy as np
import pytest
import sympy as sp

from hoverfmu.cosim.studies.stability import (HAWKMOTH_CODE_U_TRIM, design_transfer_function, dominant_pair, es_eigenvalues,
                             lie_bracket, open_loop_eigenvalues, shooting_trim)


def _three_figures(value):
    return float(f"{value:.3g}")


def test_lie_bracket_by_hand():
    x, y = sp.symbols("x y")
    X = sp.Matrix([x, y])
    A, B = sp.Matrix([y, 0]), sp.Matrix([0, x])
    # [A, B] = dB/dx A - dA/dx B = (0, y) - (x, 0)
    assert lie_bracket(A, B, X) == sp.Matrix([-x, y])


def test_hawkmoth_open_loop_matches_the_paper():
    pair = dominant_pair(open_loop_eigenvalues("hawkmoth"))
    assert [_three_figures(v) for v in pair] == [-5.11e5, -1.78e4]


def test_hawkmoth_es_z2_matches_the_paper():
    pair = dominant_pair(es_eigenvalues("hawkmoth", "z2"))
    assert [_three_figures(v) for v in pair] == [-5.25e5, -1.82e4]


def test_hawkmoth_es_wdot2_pair_matches_but_hides_an_unstable_mode():
    eigenvalues = es_eigenvalues("hawkmoth", "wdot2")
    assert [_three_figures(v) for v in dominant_pair(eigenvalues)] == [-5.48e5, -1.90e4]
    # the table reports two eigenvalues; the averaged Jacobian has a third, positive one
    assert max(np.real(eigenvalues)) == pytest.approx(106.5, abs=0.5)


def test_design_model_reproduces_the_authors_transfer_function():
    # reference-notes section 2: z(s)/U(s) = -4360 / (s^2 + 16750 s) at U_trim = 0.004242, Omega * 1.08
    b, a, _ = design_transfer_function("hawkmoth")
    assert b == pytest.approx(4360, rel=1e-3) and a == pytest.approx(16750, rel=1e-3)


def test_shooting_trim_is_close_to_the_authors_value():
    assert shooting_trim("hawkmoth") == pytest.approx(HAWKMOTH_CODE_U_TRIM, rel=3e-3)
