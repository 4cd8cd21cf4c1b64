"""The research code's input box on the Wood-Berry column, shared by the tests (tests/python is on
pytest's pythonpath); the C++ side's is ipilc::wood_berry_box (detail/wood_berry.hpp)."""

import numpy as np


def wood_berry_bounds():
    """Each input within 5 % of its steady value u_ss for the set point (1, -1), u_ss = G(0)^-1 (1, -1)
    with G(0) the column's static gains: (u_min, u_max)."""
    uss = np.linalg.solve(np.array([[12.8, -18.9], [6.6, -19.4]]), [1.0, -1.0])
    return uss - 0.05 * np.abs(uss), uss + 0.05 * np.abs(uss)
