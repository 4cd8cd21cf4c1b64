"""The comparison rule of the core issue, shared by the tests (tests/python is on pytest's pythonpath)."""

import numpy as np


def assert_agree(actual, expected, tol=1e-9, what=""):
    """|actual - expected| <= tol * max(1, |expected|), elementwise."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    scale = np.maximum(1.0, np.abs(expected))
    worst = np.max(np.abs(actual - expected) / scale) if actual.size else 0.0
    assert worst <= tol, f"{what}: worst relative difference {worst:.3e} > {tol:.1e}"
