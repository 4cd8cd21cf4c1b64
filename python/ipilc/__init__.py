"""ipilc: point-to-point iterative learning control (IPILC) on a CARIMA model with an updating
reference, a header-only C++/Eigen core with a NumPy oracle."""

from importlib import import_module as _import_module
from pathlib import Path as _Path
from typing import TYPE_CHECKING, NamedTuple

from ._core import paper_cases
from .adaptive import RLS
from .constraints import Actuator, Constraints
from .controller import IPILC, DivergenceWarning, Online, StallWarning, Supervisor
from .model import Carima, PointToPoint
from .results import BatchResult, OutputViolations, Result
from .state import State

if TYPE_CHECKING:  # for type checkers; at run time these are imported on first use (__getattr__)
    from . import analysis, baselines, disturbances, identify, oracle

__version__: str  # read from the wheel's metadata on first use (__getattr__)

__all__ = [
    "Carima",
    "PointToPoint",
    "IPILC",
    "Online",
    "OutputViolations",
    "Result",
    "DivergenceWarning",
    "StallWarning",
    "Supervisor",
    "BatchResult",
    "State",
    "RLS",
    "Constraints",
    "Actuator",
    "analysis",
    "identify",
    "baselines",
    "disturbances",
    "oracle",
    "paper_cases",
    "paper_case",
    "wood_berry",
    "WoodBerryCase",
    "PaperCase",
    "get_include",
    "get_cmake_dir",
]

# The library's tools beside the controller: attributes of the package, imported on first use (PEP 562), so that
# `import ipilc` imports neither SciPy's signal and sparse modules nor matplotlib. `ipilc reproduce` and
# `ipilc bench` (ipilc.reproduce, ipilc.bench) are imported by the command line only. __version__ too is read
# on first use (importlib.metadata is a sixth of the import's time).
_SUBMODULES = ("analysis", "baselines", "disturbances", "identify", "oracle")


def __getattr__(name: str) -> object:
    value: object
    if name in _SUBMODULES:
        value = _import_module(f"{__name__}.{name}")
    elif name == "__version__":  # the one version: project(ipilc VERSION ...) in CMakeLists.txt, via the metadata
        from importlib.metadata import version

        value = version("ipilc")
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_SUBMODULES) | {"__version__"})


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
    """The paper's case 'unstable' (4.1) or 'stable' (4.2), as defined once in C++ (detail/paper_cases.hpp).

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
            return PaperCase(
                name,
                Carima(c["a"], c["b"]),
                PointToPoint(c["times"], c["values"], c["T"]),
                {k: c[k] for k in ("N", "M", "Q", "S")},
                c["lambda0"],
            )
    raise ValueError(f"no paper case {name!r}; the cases are {[c['name'] for c in paper_cases]}")


class WoodBerryCase(NamedTuple):
    """The Wood-Berry distillation column (Wood & Berry 1973; docs/mimo.md), the multivariable case.

    Attributes
    ----------
    model : Carima
        The controller's model: one time constant per output row, every channel's gain and dead time.
    plant : Carima
        The column itself, sampled exactly, each row over one denominator (with `gains` and `delays`
        of :func:`wood_berry`, a plant of the robustness study).
    task : PointToPoint
        y1 to +1 and y2 to -1 at t = 20, 40 and 60 (T = 60, dt = 1 min).
    tuning : dict
        N, M, Q, S, for ``IPILC(model, **tuning)``.
    lambda0 : float
        For ``run(task, lambda0=lambda0)``.
    box : Constraints
        The input bounds of the research code (``ipilc::wood_berry_box``): each input within 5 % of
        its steady value for the set point (1, -1), u1 in [0.2944, 0.3254], u2 in [0.1491, 0.1648];
        for ``IPILC(model, constraints=box, **tuning)`` (docs/constraints.md).
    """

    model: Carima
    plant: Carima
    task: PointToPoint
    tuning: dict  # N, M, Q, S
    lambda0: float
    box: Constraints


def wood_berry(gains=None, delays=None) -> WoodBerryCase:
    """The Wood-Berry column as defined once in C++ (detail/wood_berry.hpp).

    Parameters
    ----------
    gains : array_like, shape (2, 2), optional
        Factors on the plant's channel gains (the model keeps the nominal ones).
    delays : array_like of int, shape (2, 2), optional
        Samples added to the plant's channel dead times.

    Returns
    -------
    WoodBerryCase

    Examples
    --------
    >>> case = wood_berry()
    >>> res = IPILC(case.model, **case.tuning).run(case.task, 20, plant=case.plant)
    >>> res.y.shape, bool(res.errors[-1] < 1e-6 * res.errors[0])
    ((20, 61, 2), True)
    """
    from ._core import wood_berry as core_case

    c = core_case(gains, delays)
    dt = float(c["dt"])
    times, outputs, values = c["times"], c["outputs"], c["values"]
    per = [outputs == j for j in range(2)]
    task = PointToPoint([times[o] for o in per], [values[o] for o in per], c["T"], dt=dt)
    return WoodBerryCase(
        Carima(c["a"].reshape(-1, 2, 2), c["b"].reshape(-1, 2, 2), dt=dt),
        Carima(c["plant_a"].reshape(-1, 2, 2), c["plant_b"].reshape(-1, 2, 2), dt=dt),
        task,
        {k: c[k] for k in ("N", "M", "Q", "S")},
        float(c["lambda0"]),
        Constraints(u_min=c["box"][0], u_max=c["box"][1]),
    )
