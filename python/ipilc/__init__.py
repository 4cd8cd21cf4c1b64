"""ipilc: point-to-point iterative learning control (IPILC) on a CARIMA model with an updating
reference, a header-only C++/Eigen core with a NumPy oracle."""

from importlib.metadata import version as _version
from pathlib import Path as _Path
from typing import NamedTuple

from . import analysis, baselines, disturbances, identify, oracle  # reproduce (matplotlib) is imported by the CLI only
from ._core import paper_cases
from .adaptive import RLS
from .constraints import Actuator, Constraints
from .controller import IPILC, DivergenceWarning, Online, Result
from .model import Carima, PointToPoint
from .results import BatchResult
from .state import State

__all__ = ["Carima", "PointToPoint", "IPILC", "Online", "Result", "DivergenceWarning", "BatchResult", "State", "RLS", "Constraints", "Actuator", "analysis", "identify", "baselines", "disturbances", "oracle",
           "paper_cases", "paper_case", "PaperCase", "get_include", "get_cmake_dir"]
__version__ = _version("ipilc")  # the one version: project(ipilc VERSION ...) in CMakeLists.txt


def get_include() -> str:
    """The folder holding ``ipilc.hpp``: the C++ headers this module was built from.

    Add it to the include path of a C++ build, with Eigen 3.4 (pip's ``cmeel-eigen``, installed
    with ipilc, or the system's). From CMake, prefer the package: :func:`get_cmake_dir`.
    """
    return str(_Path(__file__).resolve().parent / "include")


def get_cmake_dir() -> str:
    """The folder holding ``ipilcConfig.cmake``, for ``find_package(ipilc CONFIG)`` in a C++ project.

    ``cmake -Dipilc_DIR="$(python -c 'import ipilc; print(ipilc.get_cmake_dir())')"``, then
    ``find_package(ipilc 0.2 CONFIG REQUIRED)`` and ``target_link_libraries(app PRIVATE ipilc::ipilc)``.
    Eigen comes from the ``cmeel-eigen`` installed beside ipilc (or the system's).
    """
    return str(_Path(__file__).resolve().parent / "share" / "cmake" / "ipilc")


class PaperCase(NamedTuple):
    """One of the paper's systems (section 4, docs/conventions.md §6).

    Attributes
    ----------
    name : str
        'unstable' (section 4.1) or 'stable' (section 4.2).
    model : Carima
        The plant and model.
    task : PointToPoint
        The critical times and targets.
    tuning : dict
        N, M, Q, S, for ``IPILC(model, **tuning)``.
    lambda0 : float
        For ``run(task, lambda0=lambda0)``.
    """

    name: str
    model: Carima
    task: PointToPoint
    tuning: dict  # N, M, Q, S
    lambda0: float


def paper_case(name: str) -> PaperCase:
    """The paper's case 'unstable' (4.1) or 'stable' (4.2), as defined once in C++ (paper_cases.hpp).

    Parameters
    ----------
    name : {'unstable', 'stable'}
        Which case.

    Returns
    -------
    PaperCase

    Examples
    --------
    >>> case = paper_case("stable")
    >>> IPILC(case.model, **case.tuning).run(case.task, 2, lambda0=case.lambda0).errors.shape
    (2,)
    """
    for c in paper_cases:
        if c["name"] == name:
            return PaperCase(name, Carima(c["a"], c["b"]), PointToPoint(c["times"], c["values"], c["T"]),
                             {k: c[k] for k in ("N", "M", "Q", "S")}, c["lambda0"])
    raise ValueError(f"no paper case {name!r}; the cases are {[c['name'] for c in paper_cases]}")
