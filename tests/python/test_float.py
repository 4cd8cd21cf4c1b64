"""The float instantiation matches double to float accuracy on the paper's cases."""

import numpy as np
import pytest

import ipilc


@pytest.mark.parametrize("name", ["unstable", "stable"])
@pytest.mark.parametrize("reference", ["updating", "fixed"])
def test_float_matches_double(name, reference):
    case = ipilc.paper_case(name)
    ctl = ipilc.IPILC(case.model, **case.tuning)
    d = ctl.run(case.task, 30, reference=reference)
    f = ctl.run(case.task, 30, reference=reference, dtype=np.float32)
    assert f.y.dtype == np.float32 and f.u.dtype == np.float32
    # Signals: float's rounding (eps = 6e-8) accumulates over 30 batches of feedback and learning;
    # measured up to 2.4e-6 of the signal scale (u, stable case), bounded here by 1e-5 (~170 eps).
    scale_y, scale_u = np.abs(d.y).max(), np.abs(d.u).max()
    assert np.abs(f.y - d.y).max() <= 1e-5 * scale_y
    assert np.abs(f.u - d.u).max() <= 1e-5 * scale_u
    # E_p is a sum of squared point errors: compare its square root (an output error) on that scale
    # until double's E_p drops below float's resolution of the outputs.
    assert np.abs(np.sqrt(f.errors) - np.sqrt(d.errors)).max() <= 1e-5 * scale_y
    assert np.sqrt(f.errors[-1]) <= np.sqrt(d.errors[-1]) + 1e-5 * scale_y  # converges as far as double
