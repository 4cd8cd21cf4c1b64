"""The paper's section 4 claims, each as a test that fails if the claim stops holding, plus what the
paper does not say, measured (docs/paper-notes.md discusses each).

Initial reference r(.,1): 'linear' (ipilc.reproduce.INITIAL_REFERENCE), the one the figures use;
the smooth reference is tested too, because there the UR-vs-FR claim does not hold at first.
"""

import numpy as np
import pytest

import ipilc
from ipilc import baselines, disturbances

ITERATIONS, SEEDS, WINDOW = 30, range(20), slice(10, 30)  # iterations 11-30


def first_below(errors, level=1e-6):
    hit = np.flatnonzero(np.asarray(errors) < level)
    return int(hit[0]) + 1 if hit.size else None


def ipilc_run(case, iterations=ITERATIONS, **kwargs):
    kwargs.setdefault("initial_reference", "linear")
    if kwargs.get("reference", "updating") == "updating":
        kwargs.setdefault("lambda0", case.lambda0)
    return ipilc.IPILC(case.model, **case.tuning).run(case.task, iterations, **kwargs)


def test_case1_ipilc_converges_where_gradient_p2p_does_not():
    case = ipilc.paper_case("unstable")
    ur = ipilc_run(case)
    assert ur.errors[-1] < 1e-8
    assert np.abs(ur.y).max() < 100  # every batch stays bounded (max about 11.1)
    assert ur.faults.sum() == 0
    grad = baselines.GradientP2P(case.model).run(case.task, ITERATIONS)
    assert grad.errors[-1] > 50  # measured 85.9: the small singular values of G_p barely move


def test_case1_norm_optimal_converges_at_the_points_with_the_output_blowing_up():
    """Not in the paper: norm-optimal P2P does converge at T = 100 (E_p ratio about 0.6 per iteration),
    but only at the four points: between them the output swings to |y| ~ 930, and after t_s the unstable
    plant, run without feedback, reaches |y| ~ 4e12."""
    case = ipilc.paper_case("unstable")
    no = baselines.NormOptimalP2P(case.model).run(case.task, ITERATIONS)
    assert np.all(np.diff(no.errors) < 0)
    assert no.errors[-1] < 1e-5
    assert np.abs(no.y[-1]).max() > 1e12
    assert np.abs(no.y[-1, : case.task.times[-1] + 1]).max() > 100  # IPILC's bound fails even up to t_s = 37


def test_case1_points_near_t2000_lifted_overflows_ipilc_converges():
    case = ipilc.paper_case("unstable")
    times = np.array([1970, 1980, 1990, 2000])
    late = ipilc.PointToPoint(times, 0.3 * times, T=2100)  # on y = 0.3 t, like case 1
    with pytest.raises(baselines.LiftedOverflowError):
        baselines.lifted_matrix(case.model, late.T)  # g_t is inf from t = 2049
    for ctl in (baselines.GradientP2P(case.model), baselines.NormOptimalP2P(case.model)):
        with pytest.raises(baselines.LiftedOverflowError):
            ctl.run(late, ITERATIONS)
    r = ipilc.IPILC(case.model, **case.tuning).run(late, ITERATIONS, lambda0=case.lambda0, initial_reference="linear")
    assert r.errors[0] > 1e5 and r.errors[-1] < 1e-8  # measured 2.6e5 -> 2.1e-11
    assert np.abs(r.y).max() < 700 and r.faults.sum() == 0  # max |y| about 600 = y_r(2000)


@pytest.mark.parametrize("initial_reference", ["linear", "zero"])
def test_case2_updating_reference_needs_at_most_half_the_iterations(initial_reference):
    case = ipilc.paper_case("stable")
    ur = first_below(ipilc_run(case, 60, initial_reference=initial_reference).errors)
    fr = first_below(ipilc_run(case, 60, reference="fixed", initial_reference=initial_reference).errors)
    assert ur is not None and fr is not None
    assert 2 * ur <= fr  # measured: linear 8 vs 28, zero 12 vs 55


def test_case2_smooth_initial_reference_fixed_is_faster_at_first():
    """Where the claim does not hold: from the smooth r(.,1) FR reaches 1e-6 first (2 vs 7), then stalls
    near 1e-10 while UR keeps converging (docs/paper-notes.md, Fig. 2b)."""
    case = ipilc.paper_case("stable")
    ur = ipilc_run(case, initial_reference="smooth").errors
    fr = ipilc_run(case, reference="fixed", initial_reference="smooth").errors
    assert first_below(fr) < first_below(ur)
    assert ur[-1] < 1e-20 and fr[-1] > 1e-12


@pytest.mark.parametrize("model, kwargs", [("eq27", {}), ("white", {"sigma": 0.1})])
def test_case2_robustness_under_disturbance(model, kwargs):
    """Mean E_p over iterations 11-30 and 20 seeds: IPILC-UR at least 3 times below both lifted baselines
    (measured: eq. 27 x6.5 gradient, x7.6 norm-optimal; white noise x8.5, x9.5)."""
    case = ipilc.paper_case("stable")
    gen = disturbances.MODELS[model]
    ctl = ipilc.IPILC(case.model, **case.tuning)
    grad, no = baselines.GradientP2P(case.model), baselines.NormOptimalP2P(case.model)
    mean = {"ur": [], "grad": [], "no": []}
    for seed in SEEDS:
        w = gen(ITERATIONS, case.task.T, seed=seed, **kwargs)
        mean["ur"].append(
            ctl.run(case.task, ITERATIONS, lambda0=case.lambda0, initial_reference="linear", disturbance=w)
            .errors[WINDOW]
            .mean()
        )
        mean["grad"].append(grad.run(case.task, ITERATIONS, disturbance=w).errors[WINDOW].mean())
        mean["no"].append(no.run(case.task, ITERATIONS, disturbance=w).errors[WINDOW].mean())
    ur = np.mean(mean["ur"])
    assert np.mean(mean["grad"]) >= 3 * ur
    assert np.mean(mean["no"]) >= 3 * ur
