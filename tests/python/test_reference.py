"""The initial reference (conventions §3): C++ against the oracle's, and its defining properties."""

import numpy as np
import pytest
from agree import assert_agree

import ipilc
from ipilc import oracle

TASK = ipilc.PointToPoint([5, 12, 30], [2.0, -1.0, 4.0], T=40)


@pytest.mark.parametrize("mode", ["smooth", "linear", "zero"])
def test_matches_oracle_and_passes_through_points(mode):
    r = ipilc.IPILC(ipilc.Carima([0.5], [1.0]), N=2, M=1).initial_reference(TASK, mode)
    assert_agree(r, oracle.reference_init(TASK, mode), 1e-12, mode)
    assert r[0] == 0.0
    np.testing.assert_array_equal(r[TASK.times], TASK.values)
    assert np.all(r[31:] == (0.0 if mode == "zero" else 4.0))  # held after t_s


def test_shapes():
    ctl = ipilc.IPILC(ipilc.Carima([0.5], [1.0]), N=2, M=1)
    lin = ctl.initial_reference(TASK, "linear")
    smooth = ctl.initial_reference(TASK, "smooth")
    zero = ctl.initial_reference(TASK, "zero")
    np.testing.assert_allclose(lin[:6], [0, 0.4, 0.8, 1.2, 1.6, 2.0])
    # Half-cosine: r(t) = y0 + (1 - cos(pi x)) / 2 (y1 - y0), x = t / 5 on the first segment.
    np.testing.assert_allclose(smooth[:6], 2.0 * (1 - np.cos(np.pi * np.arange(6) / 5)) / 2)
    assert np.count_nonzero(zero) == 3
    # Smooth stays within each segment's endpoints (no overshoot), unlike a cubic spline.
    assert smooth[5:13].max() <= 2.0 and smooth[5:13].min() >= -1.0
