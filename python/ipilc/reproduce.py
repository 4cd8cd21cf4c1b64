"""`ipilc reproduce`: the paper's section 4 (Figs. 1-6 and the claims around them), and beyond it Figs. 7-9 and
Fig. 10 (the Wood-Berry column, multivariable), as PNG figures with the data behind each as CSV, and a table of
E_p printed to the terminal.

compute() does the numerics (no matplotlib); write_figures() draws with matplotlib's Agg canvas
(matplotlib.figure.Figure, no pyplot, no global backend); table() formats the text report.
Where the paper leaves a choice open, the choice is a constant below and is discussed in
docs/paper-notes.md.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import analysis, baselines, disturbances
from .controller import IPILC
from .model import Carima, PointToPoint
from .results import BatchResult, Result

ITERATIONS = 30  # the paper's figures run 30 iterations
SEEDS = tuple(range(20))  # Fig. 6: 20 seeds per disturbance model
INITIAL_REFERENCE = "linear"  # r(.,1) for the figures; see docs/paper-notes.md (Fig. 2)
PROFILE_ITERATIONS = (1, 3, 5, 30)  # Figs. 3-5
TABLE_ITERATIONS = (1, 3, 5, 10, 30)
STUDY_ITERATIONS, STUDY_LEVEL = 60, 1e-6  # iterations to reach E_p < 1e-6, per initial reference
WHITE_SIGMA = 0.1  # white noise of about eq. (27)'s size (its RMS over t <= 100 is 0.04..0.29)
ROBUST_WINDOW = slice(10, 30)  # iterations 11-30
LATE_TIMES, LATE_T = (1970, 1980, 1990, 2000), 2100  # case 1 with its points near t = 2000, on y = 0.3 t
# Fig. 9 (beyond the paper): the learning gain against measurement noise on case 2.
GAINS, NOISE_SIGMA, NOISE_ITERATIONS = (1.0, 0.5, 0.2), 0.05, 50
NOISE_WINDOW = slice(10, 50)  # iterations 11-50
# Fig. 8 (beyond the paper): the convergence certificate, rho(W) of ipilc.analysis.
CERT_LAMBDAS = np.linspace(-1.95, -0.05, 39)  # lambda0 for rho(W) of each case
HEAT_LAMBDAS = np.linspace(-1.9, -0.1, 19)
HEAT_RATIOS = np.logspace(-2, 4, 13)  # Q/S, with Q = 5: S = 5 / ratio
# Fig. 7 (beyond the paper): actuator limits at a fraction of the unconstrained run's peak |u| and of its
# largest sample-to-sample change, over LIMIT_ITERATIONS batches. They bind, and the amplitude is above the
# smallest one that meets the points at that rate (_needed_amplitude), so the constrained optimum is E_p = 0;
# why 90 % (at 85 % IPILC's N = 4 moves too late): docs/constraints.md. The unknown-limit study: the same
# amplitude, over WINDUP_ITERATIONS batches.
LIMIT_AMPLITUDE, LIMIT_RATE, LIMIT_ITERATIONS, WINDUP_ITERATIONS = 0.9, 0.6, 60, 150
# The unknown-limit study: (reference, feedback of the applied input; None: the controller is told the limit).
WINDUP_RUNS = {
    "FR, feedback": ("fixed", True),
    "FR, no feedback": ("fixed", False),
    "UR, feedback": ("updating", True),
    "UR, no feedback": ("updating", False),
    "UR, told the limit": ("updating", None),
}
# Fig. 10 (beyond the paper): the Wood-Berry column, ipilc.wood_berry() (docs/mimo.md), over as many batches as
# docs/mimo.md's robustness study, and on its plants: the column as given, each channel's dead time one sample
# longer and shorter, each channel's gain 20 % higher and lower. The reference starts smooth, as there.
WB_ITERATIONS, WB_DELAYS, WB_GAINS, WB_INITIAL_REFERENCE = 50, (1, -1), (1.2, 0.8), "smooth"
WB_CONVERGED, WB_BLEW_UP = 1e-6, 1e3  # docs/mimo.md: E_p(50) below, E_p in some batch above, this x sum y_r^2


def first_below(errors: np.ndarray, level: float = STUDY_LEVEL) -> int | None:
    """The first iteration k (1-based) with E_p(k) < level, or None."""
    hit = np.flatnonzero(np.asarray(errors) < level)
    return int(hit[0]) + 1 if hit.size else None


def _methods(case):
    ctl = IPILC(case.model, **case.tuning)
    return {
        "IPILC-UR": lambda task, K, w=None, ir=INITIAL_REFERENCE: ctl.run(
            task, K, reference="updating", lambda0=case.lambda0, initial_reference=ir, disturbance=w
        ),
        "IPILC-FR": lambda task, K, w=None, ir=INITIAL_REFERENCE: ctl.run(
            task, K, reference="fixed", initial_reference=ir, disturbance=w
        ),
        "gradient P2P": lambda task, K, w=None, ir=None: baselines.GradientP2P(case.model).run(task, K, disturbance=w),
        "norm-optimal P2P": lambda task, K, w=None, ir=None: baselines.NormOptimalP2P(case.model).run(
            task, K, disturbance=w
        ),
    }


def _robust_seed(case, model_name: str, iterations: int, kwargs: dict, seed: int) -> dict:
    """E_p per method for one seed (a module-level function: an executor may pickle it)."""
    w = disturbances.MODELS[model_name](iterations, case.task.T, seed=seed, **kwargs)
    return {name: run(case.task, iterations, w).errors for name, run in _methods(case).items()}


def robustness(case, model_name: str, seeds=SEEDS, iterations: int = ITERATIONS, executor=None, **kwargs) -> dict:
    """E_p (len(seeds), iterations) per method under disturbances.MODELS[model_name] (stable case).

    executor: None (serially) or a concurrent.futures.Executor / dask.distributed Client, as in
    ipilc.analysis.tune (analysis.map_on): one task per seed.
    """
    import functools

    rows = analysis.map_on(executor, functools.partial(_robust_seed, case, model_name, iterations, kwargs), list(seeds))
    return {name: np.array([r[name] for r in rows]) for name in _methods(case)}


@dataclass(frozen=True)
class CaseRuns:
    """One case run by every method (keys: the method names of _methods)."""

    errors: dict[str, np.ndarray]  # E_p(k), k = 1..iterations
    max_y: dict[str, float]  # max |y| over all iterations and t


@dataclass(frozen=True)
class LateRuns:
    """Case 1 with its points near t = 2000: IPILC-UR, and what each lifted computation says."""

    errors: np.ndarray
    max_y: float
    lifted: dict[str, str]  # "no error" or the LiftedMatrixError raised


@dataclass(frozen=True)
class NoiseRuns:
    """Case 2 under measurement noise, per learning gain: the true E_p (seeds, iterations), and the
    noise-free E_p (iterations) for the speed each gain costs."""

    noisy: dict[float, np.ndarray]
    clean: dict[float, np.ndarray]


def noise_study(case, seeds=SEEDS, iterations: int = NOISE_ITERATIONS, sigma: float = NOISE_SIGMA) -> NoiseRuns:
    """IPILC-UR with gamma in GAINS; measurement noise white(sigma), the same draws for every gamma."""
    noisy, clean = {}, {}
    for gamma in GAINS:
        ctl = IPILC(case.model, **case.tuning, gamma=gamma)
        runs = [
            ctl.run(
                case.task,
                iterations,
                lambda0=case.lambda0,
                initial_reference=INITIAL_REFERENCE,
                noise=disturbances.white(iterations, case.task.T, seed=seed, sigma=sigma),
            )
            for seed in seeds
        ]
        noisy[gamma] = np.array([case.task.error(r.y) for r in runs])  # of the plant's output, not the measured one
        clean[gamma] = ctl.run(case.task, iterations, lambda0=case.lambda0, initial_reference=INITIAL_REFERENCE).errors
    return NoiseRuns(noisy, clean)


@dataclass(frozen=True)
class Certificates:
    """Fig. 8: rho(W) against lambda0 per case (UR) and with the fixed reference, with whether double
    precision determines it and the norm that certifies where it does not; E_p predicted by the map
    for the runs of Figs. 1-2; rho over (lambda0, Q/S) for case 2."""

    rho_ur: dict[str, np.ndarray]  # case -> rho at CERT_LAMBDAS
    rho_fr: dict[str, float]
    predicted: dict[str, np.ndarray]  # case -> E_p(1..K) of IPILC-UR from the map
    heat: np.ndarray  # (len(HEAT_RATIOS), len(HEAT_LAMBDAS)), case 2, UR
    determined_ur: dict[str, np.ndarray]  # case -> Convergence.rho_determined at CERT_LAMBDAS
    norm_ur: dict[str, np.ndarray]  # case -> ||W||_2 at CERT_LAMBDAS
    determined_fr: dict[str, bool]
    norm_fr: dict[str, float]
    heat_determined: np.ndarray  # as heat: False where tune ranks by the norm (rho not determined)


@dataclass(frozen=True)
class LimitRuns:
    """Fig. 7: per case, E_p of unconstrained IPILC-UR, constrained IPILC-UR and the constrained lifted
    baseline (missing when qpsolvers is, or a LiftedMatrixError's text), their last inputs, the bounds and
    the smallest |u| that meets the points under them; and case 2 against the same amplitude limit in an
    actuator the controller does not know, with and without feedback of the applied input."""

    bounds: dict[str, tuple[float, float]]  # case -> (u_max = -u_min, du_max)
    needed: dict[str, float]  # case -> the smallest u_max = -u_min that meets the points under du_max
    errors: dict[str, dict[str, np.ndarray]]  # case -> method -> E_p(1..LIMIT_ITERATIONS)
    inputs: dict[str, dict[str, np.ndarray]]  # case -> method -> u(., LIMIT_ITERATIONS)
    lifted: dict[str, str]  # case -> "no error" or why the lifted baseline did not run
    windup: dict[str, np.ndarray]  # WINDUP_RUNS label -> E_p(1..WINDUP); label + "_u": max |u| remembered per batch
    flagged: dict[str, int | None]  # WINDUP_RUNS label -> the batch the core's guard or supervisor found diverging


def _needed_amplitude(model, task: PointToPoint, du_max: float) -> float:
    """The smallest a such that some input with |u(t)| <= a and |u(t) - u(t-1)| <= du_max (u(-1) = 0)
    puts the lifted model's output on every point: the linear program min a s.t. G_p u = y_r (HiGHS)."""
    import scipy.sparse as sp
    from scipy.optimize import linprog

    Gp = baselines.point_rows(model, task)
    T = task.T
    eye, ones = sp.identity(T, format="csr"), np.ones((T, 1))
    D = eye - sp.eye(T, k=-1, format="csr")  # u(t) - u(t-1), u(-1) = 0
    rows = sp.vstack(  # x = [u; a]: |u(t)| <= a, |u(t) - u(t-1)| <= du_max
        [sp.hstack([eye, -ones]), sp.hstack([-eye, -ones]), sp.hstack([D, 0 * ones]), sp.hstack([-D, 0 * ones])],
        format="csr",
    )
    lp = linprog(
        np.r_[np.zeros(T), 1.0],
        A_ub=rows,
        b_ub=np.r_[np.zeros(2 * T), np.full(2 * T, du_max)],
        A_eq=np.c_[Gp, np.zeros(task.s)],
        b_eq=task.values,
        bounds=(None, None),
        method="highs",
    )
    if lp.status != 0:
        raise RuntimeError(f"the amplitude the points need was not found: {lp.message}")
    return float(lp.x[-1])


def limits(cases: dict, iterations: int) -> LimitRuns:
    """Fig. 7: IPILC-UR with actuator limits, against the constrained lifted baseline."""
    from .constraints import Actuator, Constraints

    bounds, needed, errors, inputs, lifted = {}, {}, {}, {}, {}
    for key, case in cases.items():
        free = IPILC(case.model, **case.tuning).run(
            case.task, iterations, lambda0=case.lambda0, initial_reference=INITIAL_REFERENCE
        )
        amp = LIMIT_AMPLITUDE * float(np.abs(free.u).max())
        rate = LIMIT_RATE * float(np.abs(np.diff(np.c_[np.zeros(iterations), free.u], axis=1)).max())
        c = Constraints(u_min=-amp, u_max=amp, du_max=rate)
        bounded = IPILC(case.model, **case.tuning, constraints=c).run(
            case.task, iterations, lambda0=case.lambda0, initial_reference=INITIAL_REFERENCE
        )
        bounds[key], needed[key] = (amp, rate), _needed_amplitude(case.model, case.task, rate)
        errors[key] = {"IPILC-UR": free.errors, "IPILC-UR, bounded": bounded.errors}
        inputs[key] = {"IPILC-UR": free.u[-1], "IPILC-UR, bounded": bounded.u[-1]}
        try:
            res = baselines.ConstrainedNormOptimalP2P(case.model, c).run(case.task, iterations)
            errors[key]["lifted QP (OSQP)"], inputs[key]["lifted QP (OSQP)"] = res.errors, res.u[-1]
            lifted[key] = "no error"
        except ImportError as err:
            lifted[key] = str(err)
        except baselines.LiftedMatrixError as err:
            lifted[key] = f"{type(err).__name__}: {err}"
    stable = cases["stable"]
    amp = bounds["stable"][0]
    windup: dict[str, np.ndarray] = {}
    flagged: dict[str, int | None] = {}
    for label, (reference, feedback) in WINDUP_RUNS.items():
        if feedback is None:  # the controller told the limit instead
            ctl = IPILC(stable.model, **stable.tuning, constraints=Constraints(u_min=-amp, u_max=amp))
            actuator = None
        else:
            ctl = IPILC(stable.model, **stable.tuning)
            actuator = Actuator(u_min=-amp, u_max=amp, feedback=feedback)
        r = ctl.run(
            stable.task,
            WINDUP_ITERATIONS,
            reference=reference,
            lambda0=stable.lambda0,
            on_divergence="ignore",
            initial_reference=INITIAL_REFERENCE,
            actuator=actuator,
        )
        windup[label] = r.errors
        windup[label + "_u"] = np.abs(r.u if r.u_commanded is None else r.u_commanded).max(axis=1)
        flagged[label] = r.diverged_at
    return LimitRuns(bounds, needed, errors, inputs, lifted, windup, flagged)


def certificates(cases: dict, iterations: int) -> Certificates:
    """The certificates of Fig. 8, each from ipilc.analysis (the map the core computes)."""
    rho_ur, rho_fr, predicted, determined_ur, norm_ur, determined_fr, norm_fr = {}, {}, {}, {}, {}, {}, {}
    for key, case in cases.items():
        ctl = IPILC(case.model, **case.tuning)
        ur = [analysis.convergence(ctl, case.task, lambda0=lam) for lam in CERT_LAMBDAS]
        rho_ur[key] = np.array([c.rho for c in ur])
        determined_ur[key] = np.array([c.rho_determined is not False for c in ur])
        norm_ur[key] = np.array([c.norm for c in ur], dtype=float)
        fr = analysis.convergence(ctl, case.task, "fixed")
        rho_fr[key], determined_fr[key] = fr.rho, fr.rho_determined is not False
        norm_fr[key] = np.nan if fr.norm is None else fr.norm
        predicted[key] = analysis.convergence(
            ctl, case.task, lambda0=case.lambda0, initial_reference=INITIAL_REFERENCE
        ).predicted(iterations)
    stable = cases["stable"]
    tuned = analysis.tune(
        stable.model,
        stable.task,
        N=stable.tuning["N"],
        M=stable.tuning["M"],
        Q=5.0,
        S=list(5.0 / HEAT_RATIOS),
        lambda0=list(HEAT_LAMBDAS),
    )
    rho = np.asarray(tuned.table["rho"], dtype=float)  # the grid in order: S outer, lambda0 inner
    ranked = np.asarray(tuned.table["rho_bound"], dtype=float)  # the norm where rho is not determined
    shape = (len(HEAT_RATIOS), len(HEAT_LAMBDAS))
    return Certificates(
        rho_ur,
        rho_fr,
        predicted,
        rho.reshape(shape),
        determined_ur,
        norm_ur,
        determined_fr,
        norm_fr,
        (ranked == rho).reshape(shape),
    )


def wood_berry_plants() -> dict[str, Carima]:
    """docs/mimo.md's 17 plants, named as there: "nominal", "d11+1" .. "d22-1" (channel 11's dead time one
    sample longer, ..), "K11x1.2" .. "K22x0.8" (channel 11's gain times 1.2, ..)."""
    from . import wood_berry

    plants = {"nominal": wood_berry().plant}
    for j, i in np.ndindex(2, 2):
        for d in WB_DELAYS:
            delays = np.zeros((2, 2), dtype=int)
            delays[j, i] = d
            plants[f"d{j + 1}{i + 1}{d:+d}"] = wood_berry(delays=delays).plant
    for j, i in np.ndindex(2, 2):
        for g in WB_GAINS:
            gains = np.ones((2, 2))
            gains[j, i] = g
            plants[f"K{j + 1}{i + 1}x{g:g}"] = wood_berry(gains=gains).plant
    return plants


@dataclass(frozen=True)
class WoodBerryRuns:
    """Fig. 10: every method on the column as given, and IPILC-UR and -FR on the plants of
    wood_berry_plants(), WB_ITERATIONS batches each."""

    runs: dict[str, BatchResult]  # method -> its run on the nominal plant: y (K, T+1, 2), u (K, T, 2)
    plants: dict[str, dict[str, np.ndarray]]  # "IPILC-UR" / "IPILC-FR" -> plant -> E_p(1..K)
    flagged: dict[str, dict[str, int | None]]  # as plants: the batch the core's supervisor found diverging


def wood_berry_runs(iterations: int = WB_ITERATIONS) -> WoodBerryRuns:
    """IPILC-UR, -FR and the MIMO lifted baselines on ipilc.wood_berry(); UR and FR on the 17 plants."""
    from . import wood_berry

    case = wood_berry()
    ctl = IPILC(case.model, **case.tuning)

    def ipilc_run(reference: str, plant: Carima) -> Result:  # FR diverges on some plants: shown, not warned of
        return ctl.run(
            case.task,
            iterations,
            reference=reference,
            lambda0=case.lambda0,
            initial_reference=WB_INITIAL_REFERENCE,
            plant=plant,
            on_divergence="ignore",
        )

    runs: dict[str, BatchResult] = {
        "IPILC-UR": ipilc_run("updating", case.plant),
        "IPILC-FR": ipilc_run("fixed", case.plant),
        "gradient P2P": baselines.GradientP2P(case.model).run(case.task, iterations, plant=case.plant),
        "norm-optimal P2P": baselines.NormOptimalP2P(case.model).run(case.task, iterations, plant=case.plant),
    }
    plants: dict[str, dict[str, np.ndarray]] = {}
    flagged: dict[str, dict[str, int | None]] = {}
    for name, reference in (("IPILC-UR", "updating"), ("IPILC-FR", "fixed")):
        res = {key: ipilc_run(reference, plant) for key, plant in wood_berry_plants().items()}
        plants[name] = {key: r.errors for key, r in res.items()}
        flagged[name] = {key: r.diverged_at for key, r in res.items()}
    return WoodBerryRuns(runs, plants, flagged)


@dataclass(frozen=True)
class Section4:
    """Everything section 4 shows, as arrays (see the figure writers for what goes where)."""

    iterations: int
    seeds: int
    unstable: CaseRuns  # Fig. 1
    stable: CaseRuns  # Fig. 2 (a)
    stable_smooth: dict[str, np.ndarray]  # Fig. 2 (b): IPILC-UR and -FR from the smooth r(.,1)
    profiles: Result  # Figs. 3-5: IPILC-UR on case 2
    study: dict[tuple[str, str], dict[str, int | None]]  # (case, r(.,1)) -> first k with E_p < level
    eq27: dict[str, np.ndarray]  # Fig. 6 (a): E_p (seeds, iterations) per method
    white: dict[str, np.ndarray]  # Fig. 6 (b)
    late: LateRuns
    noise: NoiseRuns  # Fig. 9, beyond the paper
    certificates: Certificates  # Fig. 8, beyond the paper
    limits: LimitRuns  # Fig. 7, beyond the paper
    wood_berry: WoodBerryRuns  # Fig. 10, beyond the paper: multivariable


def compute(iterations: int = ITERATIONS, seeds=SEEDS) -> Section4:
    """Runs section 4: both cases by every method, the studies and the robustness runs."""
    from . import paper_case

    unstable, stable = paper_case("unstable"), paper_case("stable")
    runs = {}
    for key, case in (("unstable", unstable), ("stable", stable)):
        runs[key] = {name: run(case.task, iterations) for name, run in _methods(case).items()}
    m = _methods(stable)
    stable_smooth = {name: m[name](stable.task, iterations, ir="smooth").errors for name in ("IPILC-UR", "IPILC-FR")}
    study = {}
    for key, case in (("unstable", unstable), ("stable", stable)):
        m = _methods(case)
        for ir in ("smooth", "linear", "zero"):
            study[key, ir] = {
                name: first_below(m[name](case.task, STUDY_ITERATIONS, ir=ir).errors)
                for name in ("IPILC-UR", "IPILC-FR")
            }
    late = PointToPoint(LATE_TIMES, 0.3 * np.array(LATE_TIMES), LATE_T)
    r = IPILC(unstable.model, **unstable.tuning).run(
        late, iterations, lambda0=unstable.lambda0, initial_reference=INITIAL_REFERENCE
    )
    lifted = {}
    for name, call in (
        ("lifted matrix G", lambda: baselines.lifted_matrix(unstable.model, LATE_T)),
        ("gradient P2P", lambda: baselines.GradientP2P(unstable.model).run(late, iterations)),
        ("norm-optimal P2P", lambda: baselines.NormOptimalP2P(unstable.model).run(late, iterations)),
    ):
        try:
            call()
            lifted[name] = "no error"
        except baselines.LiftedMatrixError as err:
            lifted[name] = f"{type(err).__name__}: {err}"

    def case_runs(res):
        return CaseRuns({n: r.errors for n, r in res.items()}, {n: float(np.abs(r.y).max()) for n, r in res.items()})

    return Section4(
        iterations=iterations,
        seeds=len(seeds),
        unstable=case_runs(runs["unstable"]),
        stable=case_runs(runs["stable"]),
        stable_smooth=stable_smooth,
        profiles=runs["stable"]["IPILC-UR"],
        study=study,
        eq27=robustness(stable, "eq27", seeds, iterations),
        white=robustness(stable, "white", seeds, iterations, sigma=WHITE_SIGMA),
        late=LateRuns(r.errors, float(np.abs(r.y).max()), lifted),
        noise=noise_study(stable, seeds),
        certificates=certificates({"unstable": unstable, "stable": stable}, iterations),
        limits=limits({"stable": stable, "unstable": unstable}, LIMIT_ITERATIONS),
        wood_berry=wood_berry_runs(),
    )


def table(data: Section4) -> str:
    """The text report: E_p at iterations 1, 3, 5, 10, 30 per method and case, then the studies."""
    cols = [k for k in TABLE_ITERATIONS if k <= data.iterations]
    head = f"{'case':<34} {'method':<17}" + "".join(f"{'k=' + str(k):>11}" for k in cols)
    lines = [f"E_p(k) of eq. (25); initial reference '{INITIAL_REFERENCE}' unless said", head, "-" * len(head)]

    def row(case, name, e):
        lines.append(f"{case:<34} {name:<17}" + "".join(f"{e[k - 1]:>11.3e}" for k in cols))

    seeds = data.seeds
    for errors, label in (
        (data.unstable.errors, "1 unstable"),
        (data.stable.errors, "2 stable"),
        (data.stable_smooth, "2 stable, r(.,1) smooth"),
    ):
        for name, e in errors.items():
            row(label, name, e)
    for errors, label in (
        (data.eq27, f"2 + eq. 27, mean of {seeds} seeds"),
        (data.white, f"2 + white s={WHITE_SIGMA}, mean of {seeds}"),
    ):
        for name, e in errors.items():
            row(label, name, e.mean(axis=0))
    lines.append("")
    lines.append(
        "max |y| over all iterations and t: "
        + "; ".join(
            f"case {c}: " + ", ".join(f"{n} {v:.3g}" for n, v in runs.max_y.items())
            for c, runs in (("unstable", data.unstable), ("stable", data.stable))
        )
    )
    lines.append("")
    lines.append(
        f"Robustness (case 2): mean E_p over iterations 11-30, averaged over {seeds} seeds, and ratio to IPILC-UR"
    )
    for errors, label in (
        (data.eq27, "eq. 27 literal (rounding noise)"),
        (data.white, f"white noise sigma = {WHITE_SIGMA}"),
    ):
        means = {n: e[:, ROBUST_WINDOW].mean() for n, e in errors.items()}
        lines.append(
            f"  {label:<32} " + ", ".join(f"{n} {v:.4g} (x{v / means['IPILC-UR']:.2f})" for n, v in means.items())
        )
    lines.append("")
    lines.append(f"First iteration with E_p < {STUDY_LEVEL:g} (of {STUDY_ITERATIONS}), per initial reference r(.,1)")
    for (case, ir), hits in data.study.items():
        lines.append(f"  {case:<9} {ir:<7} " + ", ".join(f"{n} {'-' if h is None else h}" for n, h in hits.items()))
    lines.append("")
    late = data.late
    lines.append(
        f"Case 1 with points {list(LATE_TIMES)} on y = 0.3 t, T = {LATE_T}: IPILC-UR E_p(1) = "
        f"{late.errors[0]:.3e}, E_p({data.iterations}) = {late.errors[-1]:.3e}, "
        f"max |y| = {late.max_y:.4g}"
    )
    for name, outcome in late.lifted.items():
        lines.append(f"  {name}: {outcome}")
    lines.append("")
    lines.append(
        f"Learning gain (case 2, IPILC-UR, measurement noise sigma = {NOISE_SIGMA}, {seeds} seeds): mean true "
        f"E_p over iterations 11-{NOISE_ITERATIONS}, and the first k with E_p < {STUDY_LEVEL:g} without noise"
    )
    for gamma, e in data.noise.noisy.items():
        hit = first_below(data.noise.clean[gamma])
        lines.append(
            f"  gamma = {gamma:<4g} {e[:, NOISE_WINDOW].mean():.4g}   noise-free k = {'-' if hit is None else hit}"
        )
    lines.append("")
    lines += _fig10_lines(data.wood_berry)
    return "\n".join(lines)


def _worst(errors: dict[str, np.ndarray], k: int) -> tuple[str, float]:
    """The plant with the largest E_p(k), and that E_p."""
    key = max(errors, key=lambda p: errors[p][k - 1])
    return key, float(errors[key][k - 1])


def _sum_yr2(task: PointToPoint) -> float:
    """E_p of eq. (25) with y = 0 at every point: the scale of docs/mimo.md's criteria."""
    return float(np.sum(task.flat()[2] ** 2))


def _fig10_lines(wb: WoodBerryRuns) -> list[str]:
    """What Fig. 10 shows, for the terminal: E_p per method on the column, and the robustness counts of
    docs/mimo.md (converged: E_p(K) < WB_CONVERGED sum y_r^2; blew up: E_p > WB_BLEW_UP sum y_r^2 in a batch)."""
    task = wb.runs["IPILC-UR"].task
    K = wb.runs["IPILC-UR"].errors.size
    scale = _sum_yr2(task)
    ks = [k for k in (1, ITERATIONS, K) if k <= K]
    lines = [
        f"Wood-Berry column (ipilc.wood_berry(), 2 x 2, T = {task.T}, r(.,1) {WB_INITIAL_REFERENCE}), E_p at k = "
        + ", ".join(map(str, ks))
        + ": "
        + "; ".join(f"{n} " + ", ".join(f"{r.errors[k - 1]:.3g}" for k in ks) for n, r in wb.runs.items())
    ]
    for name, errors in wb.plants.items():
        converged = sum(bool(e[-1] < WB_CONVERGED * scale) for e in errors.values())
        blew_up = [p for p, e in errors.items() if e.max() > WB_BLEW_UP * scale]
        flagged = [f"{p} at {k}" for p, k in wb.flagged[name].items() if k is not None]
        first, last = _worst(errors, 1), _worst(errors, K)
        lines.append(
            f"  {name} on {len(errors)} plants: E_p({K}) < {WB_CONVERGED * scale:.2g} on {converged}, blew up "
            f"(E_p > {WB_BLEW_UP * scale:.2g}) on {len(blew_up)}{' (' + ', '.join(blew_up) + ')' if blew_up else ''}; "
            f"worst E_p(1) {first[1]:.2g} ({first[0]}), worst E_p({K}) {last[1]:.2g} ({last[0]}); "
            f"supervisor flagged {', '.join(flagged) if flagged else 'none'}"
        )
    return lines


def _save_csv(path: Path, header: list[str], columns: list[np.ndarray]) -> None:
    np.savetxt(path, np.column_stack(columns), delimiter=",", header=",".join(header), comments="", fmt="%.17g")


def _positive(e: np.ndarray) -> np.ndarray:
    """For a log axis: exact zeros (E_p can reach 0.0 in floating point) become gaps, not -inf."""
    return np.where(e > 0, e, np.nan)


STYLE = {
    "IPILC-UR": dict(color="C0", lw=2),
    "IPILC-FR": dict(color="C1", lw=2),
    "gradient P2P": dict(color="C3", lw=1.5),
    "norm-optimal P2P": dict(color="C2", lw=1.5, ls="--"),
}


def write_figures(data: Section4, out: Path) -> list[Path]:
    """Figs. 1-6 (the paper's), 7 (actuator limits), 8, 9 and 10 (Wood-Berry) as out/figN.png with out/figN.csv;
    returns the paths written."""
    from matplotlib.figure import Figure

    out.mkdir(parents=True, exist_ok=True)
    K = data.iterations
    k = np.arange(1, K + 1)
    paths = []

    def save(fig, n):
        p = out / f"fig{n}.png"
        fig.savefig(p, dpi=110)
        paths.extend([p, out / f"fig{n}.csv"])

    # Fig. 1: unstable case, IPILC-UR vs gradient P2P (and norm-optimal P2P, not in the paper)
    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.add_subplot()
    for name in ("IPILC-UR", "gradient P2P", "norm-optimal P2P"):
        ax.semilogy(
            k,
            _positive(data.unstable.errors[name]),
            label=f"{name} (max |y| {data.unstable.max_y[name]:.2g})",
            **STYLE[name],
        )
    ax.set(xlabel="iteration k", ylabel="E_p(k)", title="Fig. 1: case 1 (unstable), T = 100")
    ax.grid(True, which="major", alpha=0.3)
    ax.legend()
    _save_csv(
        out / "fig1.csv",
        ["k", "ipilc_ur", "gradient_p2p", "norm_optimal_p2p"],
        [k] + [data.unstable.errors[n] for n in ("IPILC-UR", "gradient P2P", "norm-optimal P2P")],
    )
    save(fig, 1)

    # Fig. 2: stable case, UR vs FR from the same initial reference: linear (a) and smooth (b)
    fig = Figure(figsize=(9.6, 4.0), layout="constrained")
    for i, (errors, label) in enumerate(((data.stable.errors, INITIAL_REFERENCE), (data.stable_smooth, "smooth"))):
        ax = fig.add_subplot(1, 2, i + 1)
        for name in ("IPILC-UR", "IPILC-FR"):
            ax.semilogy(k, _positive(errors[name]), label=name, **STYLE[name])
        ax.set(xlabel="iteration k", ylabel="E_p(k)", title=f"({'ab'[i]}) r(.,1) {label}")
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle("Fig. 2: case 2 (stable), updating vs fixed reference")
    _save_csv(
        out / "fig2.csv",
        ["k", f"ur_{INITIAL_REFERENCE}", f"fr_{INITIAL_REFERENCE}", "ur_smooth", "fr_smooth"],
        [
            k,
            data.stable.errors["IPILC-UR"],
            data.stable.errors["IPILC-FR"],
            data.stable_smooth["IPILC-UR"],
            data.stable_smooth["IPILC-FR"],
        ],
    )
    save(fig, 2)

    # Figs. 3-5: reference, output, input of IPILC-UR at iterations 1, 3, 5, 30 (stable case)
    prof = data.profiles
    task = prof.task
    its = [j for j in PROFILE_ITERATIONS if j <= K]
    for n, (field, what) in zip((3, 4, 5), (("reference", "r(t,k)"), ("y", "y(t,k)"), ("u", "u(t,k)"))):
        arr = getattr(prof, field)
        t = np.arange(arr.shape[1])
        fig = Figure(figsize=(6.4, 6.0), layout="constrained")
        ax, dx = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
        for j, c in zip(its, ("C3", "C1", "C2", "C0")):
            ax.plot(t, arr[j - 1], color=c, lw=1.2 if j < its[-1] else 2, label=f"k = {j}")
            if j != its[-1]:  # the profiles overlap at this scale: show how far each is from the last
                dx.plot(t, arr[j - 1] - arr[its[-1] - 1], color=c, lw=1.2, label=f"k = {j}")
        if field != "u":
            ax.plot(task.times, task.values, "ko", mfc="none", ms=8, label="critical points")
            dx.plot(task.times, np.zeros(task.s), "ko", mfc="none", ms=6)
        ax.set(ylabel=what, title=f"Fig. {n}: IPILC-UR, case 2, {what} at iterations {its}")
        dx.set(xlabel="t", ylabel=f"{what} - {what.replace('k', str(its[-1]))}")
        for a in (ax, dx):
            a.grid(True, alpha=0.3)
        ax.legend()
        _save_csv(out / f"fig{n}.csv", ["t"] + [f"k{j}" for j in its], [t] + [arr[j - 1] for j in its])
        save(fig, n)

    # Fig. 6: robustness, mean E_p over the seeds with the interquartile band
    fig = Figure(figsize=(9.6, 4.0), layout="constrained")
    header, cols = ["k"], [k]
    for i, (key, label) in enumerate(
        (("eq27", "eq. 27 literally (rounding noise)"), ("white", f"white noise, sigma = {WHITE_SIGMA}"))
    ):
        ax = fig.add_subplot(1, 2, i + 1)
        for name in ("IPILC-UR", "gradient P2P", "norm-optimal P2P"):
            e = getattr(data, key)[name]
            st = STYLE[name]
            q25, q75 = np.percentile(e, [25, 75], axis=0)
            ax.semilogy(k, e.mean(axis=0), label=f"{name} (mean)", **st)
            ax.fill_between(k, q25, q75, color=st["color"], alpha=0.2, lw=0)
            slug = name.lower().replace(" ", "_").replace("-", "_")
            header += [f"{key}_{slug}_{s}" for s in ("mean", "p25", "p75", "min", "max")]
            cols += [e.mean(axis=0), q25, q75, e.min(axis=0), e.max(axis=0)]
        ax.set(xlabel="iteration k", ylabel="E_p(k)", title=f"({'ab'[i]}) {label}")
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle(f"Fig. 6: case 2 under disturbance, {data.seeds} seeds (band: 25-75 percentile over seeds)")
    _save_csv(out / "fig6.csv", header, cols)
    save(fig, 6)

    # Fig. 9: the learning gain trades speed (noise-free, a) for noise (b: iterations 11-50)
    noise = data.noise
    kn = np.arange(1, NOISE_ITERATIONS + 1)
    fig = Figure(figsize=(9.6, 4.0), layout="constrained")
    ax, bx = fig.subplots(1, 2)
    header, cols = ["k"], [kn]
    for gamma, color in zip(GAINS, ("C0", "C1", "C2")):
        ax.semilogy(kn, _positive(noise.clean[gamma]), color=color, lw=2, label=f"gamma = {gamma:g}")
        e = noise.noisy[gamma]
        q25, q75 = np.percentile(e, [25, 75], axis=0)
        w = NOISE_WINDOW
        bx.semilogy(kn[w], e.mean(axis=0)[w], color=color, lw=2, label=f"gamma = {gamma:g} (mean)")
        bx.fill_between(kn[w], q25[w], q75[w], color=color, alpha=0.2, lw=0)
        header += [
            f"clean_gamma{gamma:g}",
            f"noisy_gamma{gamma:g}_mean",
            f"noisy_gamma{gamma:g}_p25",
            f"noisy_gamma{gamma:g}_p75",
        ]
        cols += [noise.clean[gamma], e.mean(axis=0), q25, q75]
    ax.set(xlabel="iteration k", ylabel="E_p(k)", title="(a) no noise: speed")
    bx.set(
        xlabel="iteration k",
        ylabel="E_p(k) of the true output",
        title=f"(b) measurement noise sigma = {NOISE_SIGMA}, {data.seeds} seeds",
    )
    for a in (ax, bx):
        a.grid(True, alpha=0.3)
        a.legend()
    fig.suptitle("Fig. 9: case 2, IPILC-UR, learning gain u = u(t,k-1) + gamma v (band: 25-75 percentile)")
    _save_csv(out / "fig9.csv", header, cols)
    save(fig, 9)

    # Fig. 8: the convergence certificate against lambda0, against the runs, and over (lambda0, Q/S)
    cert = data.certificates
    fig = Figure(figsize=(13.5, 4.2), layout="constrained")
    ax, bx, cx = fig.subplots(1, 3)
    header, cols = ["lambda0"], [np.asarray(CERT_LAMBDAS, dtype=float)]
    for key, color in (("unstable", "C3"), ("stable", "C0")):
        number = "12"[key == "stable"]
        ax.plot(CERT_LAMBDAS, cert.rho_ur[key], color=color, lw=2, label=f"case {number} ({key}), UR")
        loose = ~cert.determined_ur[key]  # hollow: double does not determine rho; the norm above it certifies
        ax.vlines(CERT_LAMBDAS[loose], cert.rho_ur[key][loose], cert.norm_ur[key][loose], color=color, lw=0.8)
        ax.plot(CERT_LAMBDAS[loose], cert.rho_ur[key][loose], "o", mfc="white", mec=color, ms=6)
        ax.plot(CERT_LAMBDAS[loose], cert.norm_ur[key][loose], "_", color=color, ms=8)
        if cert.determined_fr[key]:
            ax.axhline(cert.rho_fr[key], color=color, ls="--", lw=1.2, label=f"case {number}, FR")
        else:
            ax.axhline(cert.rho_fr[key], color=color, ls=":", lw=1.2, label=f"case {number}, FR: rho not determined")
            ax.axhline(cert.norm_fr[key], color=color, ls="-.", lw=1.0, label=f"case {number}, FR: ||W||_2, certifies")
        header += [f"rho_ur_{key}"]
        cols += [cert.rho_ur[key]]
        runs = data.stable if key == "stable" else data.unstable
        bx.semilogy(
            k, _positive(cert.predicted[key]), color=color, lw=1.5, label=f"case {'12'[key == 'stable']}: predicted"
        )
        bx.semilogy(k, _positive(runs.errors["IPILC-UR"]), "o", color=color, ms=3, label="simulated")
    ax.plot([], [], "o", mfc="white", mec="k", ms=6, label="rho not determined in double")
    ax.plot([], [], "_", color="k", ms=8, label="  its ||W||_2, which certifies")
    for key in ("unstable", "stable"):
        header += [f"determined_ur_{key}", f"norm_ur_{key}"]
        cols += [cert.determined_ur[key].astype(float), cert.norm_ur[key]]
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set(xlabel="lambda0", ylabel="rho(W)", ylim=(0, 1.05), title="(a) rho(W) against lambda0 (FR: dashed)")
    bx.set(xlabel="iteration k", ylabel="E_p(k)", title=f"(b) IPILC-UR, lambda0 = -0.8, r(.,1) {INITIAL_REFERENCE}")
    im = cx.pcolormesh(HEAT_LAMBDAS, HEAT_RATIOS, cert.heat, shading="nearest", cmap="viridis")
    cx.contour(HEAT_LAMBDAS, HEAT_RATIOS, cert.heat, levels=[0.5, 0.9], colors="w", linewidths=1)
    loose = np.argwhere(~cert.heat_determined)  # rho not determined: tune ranks these by the norm
    x, y = HEAT_LAMBDAS[loose[:, 1]], HEAT_RATIOS[loose[:, 0]]
    cx.plot(x, y, "x", color="r", ms=7, clip_on=False, label="rho not determined")
    if loose.size:
        cx.legend(fontsize=8, loc="upper right")
    cx.set(yscale="log", xlabel="lambda0", ylabel="Q / S (Q = 5)", title="(c) case 2: rho(W) (white: 0.5, 0.9)")
    fig.colorbar(im, ax=cx, label="rho(W)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="lower left", ncol=2)
    bx.grid(True, alpha=0.3)
    bx.legend(fontsize=8)
    fig.suptitle("Fig. 8: the convergence certificate (ipilc.analysis); hollow, x: rho not determined in double")
    _save_csv(out / "fig8.csv", header, cols)
    heat_header = ["q_over_s"] + [f"lambda0_{lam:.2f}" for lam in HEAT_LAMBDAS]
    _save_csv(out / "fig8_heat.csv", heat_header, [HEAT_RATIOS] + list(cert.heat.T))
    save(fig, 8)
    paths.append(out / "fig8_heat.csv")

    # Fig. 7: what actuator limits cost in convergence, and a limit the controller is not told
    save(_fig7(data.limits, out), 7)
    paths += [out / "fig7_inputs.csv", out / "fig7_bounds.csv", out / "fig7_windup.csv"]

    # Fig. 10: the Wood-Berry column, multivariable: the methods, the signals, and the plants of docs/mimo.md
    save(_fig10(data.wood_berry, out), 10)
    paths += [out / "fig10_outputs.csv", out / "fig10_inputs.csv", out / "fig10_plants.csv"]
    return paths


FIG7_STYLES = {"IPILC-UR": ("C0", "-"), "IPILC-UR, bounded": ("C1", "-"), "lifted QP (OSQP)": ("C2", "--")}
WINDUP_LOOKS = {
    "FR, feedback": ("C1", "-"),
    "FR, no feedback": ("C3", "--"),
    "UR, feedback": ("C0", "-"),
    "UR, no feedback": ("C4", "--"),
    "UR, told the limit": ("k", ":"),
}
NOTE_WIDTH = 200  # characters a line of Fig. 7's note (fontsize 8, 13.5 in wide; the tests check that it fits)


def _slug(name: str) -> str:
    return name.replace(", ", "_").replace(" ", "_")


def _fig7_note(lim: LimitRuns) -> str:
    """The note under Fig. 7: what panel (c) shows and why (docs/conventions.md §10), from the data; and
    why a lifted baseline is missing, in full."""
    import textwrap

    amp = lim.bounds["stable"][0]
    w = {label: lim.windup[label][-1] for label in WINDUP_RUNS}
    wound = lim.windup["FR, no feedback_u"][-1] / amp
    note = (
        f"(c, f) The actuator clips the command to |u| <= {amp:.3g}, and the controller is not told. With FR, "
        f"E_p stops at {w['FR, feedback']:.2g} whether the applied input is reported or not; not reported, the "
        f"input the controller remembers winds up to {wound:.0f} times the limit (f). With UR, reporting the "
        "applied input does not help: the reference relaxes toward the clipped output, which predictions made "
        "for unclipped moves do not explain, and E_p grows batch after batch "
        f"(k = {WINDUP_ITERATIONS}: {w['UR, feedback']:.3g} reported, {w['UR, no feedback']:.3g} not); the "
        f"core's supervisor flags it as divergence at batch {lim.flagged['UR, feedback']} (reported) and "
        f"{lim.flagged['UR, no feedback']} (not): E_p rose ten batches in a row past ten times its best. "
        f"Told the limit (Constraints), UR meets the points (E_p({WINDUP_ITERATIONS}) = "
        f"{w['UR, told the limit']:.2g}). docs/conventions.md §10."
    )
    lines = [textwrap.fill(note, NOTE_WIDTH, break_on_hyphens=False)]
    for key, why in lim.lifted.items():
        if why != "no error":
            text = f"Case {'12'[key == 'stable']}: the lifted QP was not run: {why}"
            lines.append(textwrap.fill(text, NOTE_WIDTH, break_on_hyphens=False))
    return "\n".join(lines)


def _fig7_lines(lim: LimitRuns) -> list[str]:
    """What Fig. 7 shows, for the terminal: the bounds, what the points need, the last E_p of each run."""
    lines = []
    for key, runs in lim.errors.items():
        amp, rate = lim.bounds[key]
        number = "12"[key == "stable"]
        last = ", ".join(f"{name} {e[-1]:.4g}" for name, e in runs.items())
        lines.append(
            f"Fig. 7, case {number}: |u| <= {amp:.4g}, |du| <= {rate:.4g} (the smallest |u| bound that meets the "
            f"points at that rate: {lim.needed[key]:.4g}); E_p({next(iter(runs.values())).size}): {last}"
        )
        if lim.lifted[key] != "no error":
            lines.append(f"Fig. 7, case {number}: the constrained lifted baseline was not run: {lim.lifted[key]}")
    lines.append(
        f"Fig. 7 (c), case 2, |u| <= {lim.bounds['stable'][0]:.4g} not told to the controller, E_p(1) -> "
        f"E_p({WINDUP_ITERATIONS}) and the largest |u| it remembers: "
        + "; ".join(
            f"{label} {lim.windup[label][0]:.4g} -> {lim.windup[label][-1]:.4g}, {lim.windup[label + '_u'][-1]:.4g}"
            for label in WINDUP_RUNS
        )
    )
    return lines


def _fig7(lim: LimitRuns, out: Path):
    """Fig. 7 as a Figure (not saved), with its data written to out/fig7.csv (E_p), fig7_inputs.csv
    (the last inputs), fig7_bounds.csv and fig7_windup.csv."""
    from matplotlib.figure import Figure

    K = lim.errors["stable"]["IPILC-UR"].size
    k = np.arange(1, K + 1)
    fig = Figure(figsize=(13.5, 8.4), layout="constrained")
    axes = fig.subplots(2, 3)
    header, cols = ["k"], [k]
    t = np.arange(lim.inputs["stable"]["IPILC-UR"].size)
    u_header, u_cols = ["t"], [t]
    for row, key in enumerate(("stable", "unstable")):
        ex, ux = axes[row, 0], axes[row, 1]
        amp, rate = lim.bounds[key]
        need = lim.needed[key]
        number = "12"[key == "stable"]
        for name, e in lim.errors[key].items():
            color, ls = FIG7_STYLES[name]
            last = "0" if e[-1] == 0 else f"{e[-1]:.1e}"
            ex.semilogy(k, _positive(e), color=color, ls=ls, lw=2, label=f"{name} (E_p({K}) {last})")
            u = lim.inputs[key][name]
            ux.step(t, u, where="post", color=color, ls=ls, lw=1.5)
            header.append(f"{key}_{_slug(name)}")
            cols.append(e)
            u_header.append(f"{key}_{_slug(name)}")
            u_cols.append(u)
        ux.axhline(amp, color="k", lw=0.8, ls=":")
        ux.axhline(-amp, color="k", lw=0.8, ls=":", label=f"bounds |u| <= {amp:.3g}, |du| <= {rate:.3g}")
        ux.axhline(need, color="0.4", lw=0.8, ls="-.")
        ux.axhline(-need, color="0.4", lw=0.8, ls="-.", label=f"|u| the points need: {need:.3g}")
        ex.set(
            xlabel="iteration k",
            ylabel="E_p(k)",
            title=f"({'ad'[row]}) case {number} ({key}): E_p; the bounds admit E_p = 0",
        )
        title = f"({'be'[row]}) case {number}: inputs, k = {K} (lines as in {'ad'[row]})"
        ux.set(xlabel="t", ylabel=f"u(t, {K})", title=title)
        ex.grid(True, alpha=0.3)
        ex.legend(fontsize=8)
        ux.grid(True, alpha=0.3)
        ux.legend(fontsize=8, loc="lower left")
    kw = np.arange(1, WINDUP_ITERATIONS + 1)
    wx, cx = axes[0, 2], axes[1, 2]
    amp = lim.bounds["stable"][0]
    for label, (color, ls) in WINDUP_LOOKS.items():
        wx.semilogy(kw, _positive(lim.windup[label]), color=color, ls=ls, lw=2, label=label)
        cx.semilogy(kw, lim.windup[label + "_u"], color=color, ls=ls, lw=2, label=label)
    cx.axhline(amp, color="0.5", lw=0.8, label="actuator limit")
    wx.set(xlabel="iteration k", ylabel="E_p(k)", title=f"(c) case 2: |u| <= {amp:.3g}, not told")
    cx.set(xlabel="iteration k", ylabel="max |u| the controller remembers", title="(f) windup without feedback")
    for a in (wx, cx):
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(
        f"Fig. 7: actuator limits |u| <= {LIMIT_AMPLITUDE:.0%} of the unconstrained peak, |du| <= {LIMIT_RATE:.0%} "
        "of its largest step: they bind, and the points stay within reach (conventions §10)"
    )
    fig.supxlabel(_fig7_note(lim), x=0.01, ha="left", multialignment="left", fontsize=8)
    _save_csv(out / "fig7.csv", header, cols)
    _save_csv(out / "fig7_inputs.csv", u_header, u_cols)
    cases = ("stable", "unstable")
    _save_csv(
        out / "fig7_bounds.csv",
        ["case", "u_max", "du_max", "u_needed"],
        [np.array([2, 1])]
        + [np.array([lim.bounds[c][i] for c in cases]) for i in (0, 1)]
        + [np.array([lim.needed[c] for c in cases])],
    )
    names = [_slug(label) for label in WINDUP_RUNS]
    _save_csv(
        out / "fig7_windup.csv",
        ["k"] + names + [f"{n}_max_u" for n in names],
        [kw] + [lim.windup[label] for label in WINDUP_RUNS] + [lim.windup[label + "_u"] for label in WINDUP_RUNS],
    )
    return fig


WB_CHANNELS = {"11": "C0", "12": "C1", "21": "C2", "22": "C3"}  # Fig. 10 (d, e): a colour per channel,
WB_CHANGES = dict(  # a line per change, keyed as the plants' names end
    zip([f"{d:+d}" for d in WB_DELAYS] + [f"x{g:g}" for g in WB_GAINS], ("-", "--", ":", "-."), strict=True)
)


def _plant_look(plant: str) -> dict:
    """Fig. 10 (d, e): how a plant of wood_berry_plants() is drawn."""
    if plant == "nominal":
        return dict(color="k", lw=2.5, ls="-")
    return dict(color=WB_CHANNELS[plant[1:3]], lw=1.2, ls=WB_CHANGES[plant[3:]])


def _fig10(wb: WoodBerryRuns, out: Path):
    """Fig. 10 as a Figure (not saved), with its data written to out/fig10.csv (E_p on the column, a),
    fig10_outputs.csv and fig10_inputs.csv (b, c) and fig10_plants.csv (E_p on every plant, d-f)."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    ur, fr = wb.runs["IPILC-UR"], wb.runs["IPILC-FR"]
    task, K = ur.task, ur.errors.size
    k, t = np.arange(1, K + 1), np.arange(task.T + 1)
    level = WB_CONVERGED * _sum_yr2(task)
    fig = Figure(figsize=(13.5, 8.4), layout="constrained")
    (ax, yx, ux), (dx, fx, wx) = fig.subplots(2, 3)

    header, cols = ["k"], [k]
    for name, r in wb.runs.items():
        ax.semilogy(k, _positive(r.errors), label=f"{name} (E_p({K}) {r.errors[-1]:.1e})", **STYLE[name])
        header.append(name.lower().replace(" ", "_").replace("-", "_"))
        cols.append(r.errors)
    ax.set(xlabel="batch k", ylabel="E_p(k)", title="(a) the column as given: E_p")
    _save_csv(out / "fig10.csv", header, cols)

    # (b, c): batch 1 (the same for UR and FR: the same r(.,1), from rest) and the last batch of each
    runs = {  # label -> (the run, its row, the CSV tag, the line)
        "k = 1": (ur, 0, "k1", dict(lw=1, ls=":")),
        f"UR, k = {K}": (ur, -1, f"ur_k{K}", dict(lw=2, ls="-")),
        f"FR, k = {K}": (fr, -1, f"fr_k{K}", dict(lw=1, ls="--")),
    }
    y_header, y_cols, u_header, u_cols = ["t"], [t], ["t"], [t[:-1]]
    for j, color in enumerate(("C4", "C5")):
        for label, (r, row, tag, look) in runs.items():
            yx.plot(t, r.y[row, :, j], color=color, label=f"y{j + 1}, {label}", **look)
            ux.step(t[:-1], r.u[row, :, j], where="post", color=color, label=f"u{j + 1}, {label}", **look)
            y_header.append(f"y{j + 1}_{tag}")
            y_cols.append(r.y[row, :, j])
            u_header.append(f"u{j + 1}_{tag}")
            u_cols.append(r.u[row, :, j])
        times, values = task.per_output[j]
        yx.plot(times, values, "o", color=color, mfc="none", ms=9, mew=1.5)
    yx.plot([], [], "ko", mfc="none", ms=9, mew=1.5, label="critical points")
    yx.set(xlabel="t (min)", ylabel="y(t, k)", title="(b) outputs: y1 top composition, y2 bottom")
    ux.set(xlabel="t (min)", ylabel="u(t, k)", title="(c) inputs: u1 reflux, u2 steam")
    _save_csv(out / "fig10_outputs.csv", y_header, y_cols)
    _save_csv(out / "fig10_inputs.csv", u_header, u_cols)

    p_header, p_cols = ["k"], [k]
    for axis, name in ((dx, "IPILC-UR"), (fx, "IPILC-FR")):
        for plant, e in wb.plants[name].items():
            axis.semilogy(k, _positive(e), **_plant_look(plant))
            p_header.append(f"{name[-2:].lower()}_{plant}")
            p_cols.append(e)
        axis.axhline(level, color="0.5", lw=0.8)
        axis.set(
            xlabel="batch k",
            ylabel="E_p(k)",
            title=f"({'de'[axis is fx]}) {name} on the {len(wb.plants[name])} plants"
            + " (lines as in d)" * (axis is fx),
        )
    _save_csv(out / "fig10_plants.csv", p_header, p_cols)
    keys = list(wb.plants["IPILC-UR"])
    x = np.arange(len(keys))
    for name, marker in (("IPILC-UR", "o"), ("IPILC-FR", "s")):
        wx.semilogy(x, [wb.plants[name][p][-1] for p in keys], marker, color=STYLE[name]["color"])
    wx.axhline(level, color="0.5", lw=0.8)
    wx.set_xticks(x, keys, rotation=90, fontsize=8)
    wx.set(ylabel=f"E_p({K})", title=f"(f) E_p({K}) per plant: UR o, FR squares")
    handles = [Line2D([], [], **_plant_look("nominal"), label="nominal")]
    handles += [Line2D([], [], color=c, lw=1.2, label=f"channel {ch}") for ch, c in WB_CHANNELS.items()]
    handles += [
        Line2D([], [], color="k", lw=1.2, ls=ls, label=f"dead time {ch}" if ch[0] in "+-" else f"gain {ch}")
        for ch, ls in WB_CHANGES.items()
    ]
    dx.legend(handles=handles, fontsize=7, ncol=3, loc="lower left")
    for a in (ax, yx, ux):
        a.legend(fontsize=7)
    for a in (ax, yx, ux, dx, fx, wx):
        a.grid(True, alpha=0.3)
    fig.suptitle(
        f"Fig. 10: the Wood-Berry column (ipilc.wood_berry(), docs/mimo.md), 2 outputs and 2 inputs, T = {task.T}, "
        f"r(.,1) {WB_INITIAL_REFERENCE}\n(d-f) on the column and with each dead time one sample longer or shorter, "
        f"each gain 20 % higher or lower; grey: converged, E_p < {level:.2g} ({WB_CONVERGED:g} of sum y_r^2)"
    )
    return fig


def main(out: str | Path = "out") -> int:
    from .analysis import _blas

    start = time.perf_counter()
    with _blas(1):  # small dense problems: one BLAS thread (docs/tuning.md)
        data = compute()
    computed = time.perf_counter() - start
    paths = write_figures(data, Path(out))
    elapsed = time.perf_counter() - start
    print(table(data))
    print("")
    print(f"wrote {len(paths)} files to {Path(out)}/: " + ", ".join(p.name for p in paths))
    print("\n".join(_fig7_lines(data.limits)))
    print(f"section 4 computed in {computed:.2f} s, figures written, {elapsed:.2f} s in all")
    return 0
