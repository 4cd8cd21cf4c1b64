"""ipilc: point-to-point iterative learning control (IPILC) on a CARIMA model with an updating
reference, a header-only C++/Eigen core with a NumPy oracle."""

from typing import NamedTuple

from . import baselines, disturbances, oracle  # reproduce (matplotlib) is imported by the CLI only
from ._core import paper_cases
from .controller import IPILC, Online, Result
from .model import Carima, PointToPoint

__all__ = ["Carima", "PointToPoint", "IPILC", "Online", "Result", "baselines", "disturbances", "oracle",
           "paper_cases", "paper_case", "PaperCase"]
__version__ = "0.1.0"


class PaperCase(NamedTuple):
    """One of the paper's systems (section 4): IPILC(model, **tuning).run(task, lambda0=lambda0)."""

    name: str
    model: Carima
    task: PointToPoint
    tuning: dict  # N, M, Q, S
    lambda0: float


def paper_case(name: str) -> PaperCase:
    """The paper's case 'unstable' (4.1) or 'stable' (4.2), as defined once in C++ (paper_cases.hpp)."""
    for c in paper_cases:
        if c["name"] == name:
            return PaperCase(name, Carima(c["a"], c["b"]), PointToPoint(c["times"], c["values"], c["T"]),
                             {k: c[k] for k in ("N", "M", "Q", "S")}, c["lambda0"])
    raise ValueError(f"no paper case {name!r}; the cases are {[c['name'] for c in paper_cases]}")
