"""Adaptive IPILC (ipilc.RLS, ipilc::Adaptive): against the oracle's own RLS, on the mismatch cases
where the fixed wrong model diverges or swings, the estimate's convergence, the two guards, Online
and firmware_sim, and bad settings."""

import subprocess

import numpy as np
import pytest
from agree import assert_agree
from loop import drive

import ipilc
from ipilc import _core, oracle

MODEL = ipilc.Carima([-1.5, 0.7], [1.0, 0.5])
TASK = ipilc.PointToPoint([32, 40, 65, 92], [6, 8, -5, 9], 100)
# The mismatch cases: with the wrong model, FR diverges; UR passes through a huge transient.
FR_PLANT = ipilc.Carima([-1.5, 0.7], [0.4, 0.9])
UR_PLANT = ipilc.Carima([-1.5, 0.7], [0.3, 1.2])
CASES = [("fixed", FR_PLANT), ("updating", UR_PLANT)]


def scaled(x, ref):
    s = max(1.0, float(np.abs(ref).max()))
    return x / s, ref / s


@pytest.mark.parametrize("reference, plant", CASES)
@pytest.mark.parametrize("rls", [ipilc.RLS(), ipilc.RLS(forgetting=0.9, initial_covariance=100.0)])
def test_adaptive_agrees_with_the_oracle(reference, plant, rls):
    kw = dict(reference=reference, plant=plant, adapt=rls)
    res = ipilc.IPILC(MODEL).run(TASK, 20, **kw)
    ref = oracle.IPILC(MODEL).run(TASK, 20, **kw)
    for what in ("u", "y", "reference"):
        assert_agree(*scaled(getattr(res, what), getattr(ref, what)), 1e-9, what)
    assert_agree(res.errors, ref.errors, 1e-9, "E_p")
    for mine, theirs in zip(res.models, ref.models):
        assert_agree(np.r_[mine.a, mine.b], np.r_[theirs.a, theirs.b], 1e-9, "model")
    assert res.adaptation == ref.adaptation
    np.testing.assert_array_equal(np.r_[res.models[0].a, res.models[0].b], np.r_[MODEL.a, MODEL.b])


@pytest.mark.filterwarnings(
    "ignore::ipilc.DivergenceWarning"
)  # a wrong model diverges on purpose (test_divergence.py tests the warning)
def test_adaptive_agrees_with_the_oracle_under_noise_and_a_repeating_disturbance():
    rng = np.random.default_rng(2)
    K = 12
    w = np.tile(0.2 * np.sin(np.arange(101) / 5.0), (K, 1))  # repeats every batch: cancels in eq. (11)
    kw = dict(
        plant=FR_PLANT,
        reference="fixed",
        disturbance=w,
        noise=rng.normal(0, 1e-3, (K, 101)),
        adapt=ipilc.RLS(forgetting=0.95),
    )
    res = ipilc.IPILC(MODEL, gamma=0.5).run(TASK, K, **kw)
    ref = oracle.IPILC(MODEL, gamma=0.5).run(TASK, K, **kw)
    assert_agree(*scaled(res.u, ref.u), 1e-9, "u")
    assert_agree(res.errors, ref.errors, 1e-9, "E_p")


@pytest.mark.filterwarnings(
    "ignore::ipilc.DivergenceWarning"
)  # a wrong model diverges on purpose (test_divergence.py tests the warning)
@pytest.mark.parametrize("reference, plant", CASES)
def test_adaptive_converges_where_the_wrong_model_does_not(reference, plant):
    ctl = ipilc.IPILC(MODEL)
    wrong = ctl.run(TASK, 30, reference=reference, plant=plant)
    ideal = ipilc.IPILC(plant).run(TASK, 30, reference=reference, plant=plant)
    adaptive = ctl.run(TASK, 30, reference=reference, plant=plant, adapt=ipilc.RLS())
    if reference == "fixed":
        assert wrong.errors[-1] > 1e8  # diverging (6e8 at batch 30)
    else:
        assert wrong.errors.max() > 1e4  # the transient (2e4 at batch 10)
    e = adaptive.errors[-1]
    assert e < 30 * ideal.errors[-1] or e < 1e-12
    assert adaptive.errors.max() < 1.0  # no transient: the first batch's data fix the model


def test_the_estimate_converges_to_the_plant():
    """Noise-free, the estimate's error is the prior's pull, proportional to 1 / initial_covariance."""
    truth = np.r_[FR_PLANT.a, FR_PLANT.b]
    errors = {}
    for c in (1e4, 1e8, 1e12):
        res = ipilc.IPILC(MODEL).run(TASK, 30, reference="fixed", plant=FR_PLANT, adapt=ipilc.RLS(initial_covariance=c))
        errors[c] = np.abs(np.r_[res.models[-1].a, res.models[-1].b] - truth).max()
    assert errors[1e12] < 1e-10
    assert errors[1e4] > 1e3 * errors[1e8] > 1e6 * errors[1e12]


def test_a_batch_without_excitation_keeps_the_model():
    res = ipilc.IPILC(MODEL).run(TASK, 40, plant=UR_PLANT, adapt=ipilc.RLS())
    assert res.adaptation["unexcited"] > 10  # converged: nothing left to learn from
    last = [np.r_[m.a, m.b] for m in res.models[-5:]]
    assert all(np.array_equal(x, last[0]) for x in last)
    no_mismatch = ipilc.IPILC(MODEL).run(TASK, 10, adapt=ipilc.RLS(min_information=1e300))
    assert no_mismatch.adaptation == {"unexcited": 10, "rejected": 0, "faulty": 0}
    np.testing.assert_array_equal(no_mismatch.errors, ipilc.IPILC(MODEL).run(TASK, 10).errors)


@pytest.mark.filterwarnings(
    "ignore::ipilc.DivergenceWarning"
)  # a wrong model diverges on purpose (test_divergence.py tests the warning)
def test_an_estimate_whose_gains_overflow_is_rejected():
    """Q = 1e301 works for b = 1e-4 but G'QG overflows for the plant's b = 1e4: kept, counted."""
    small, big = ipilc.Carima([-0.5], [1e-4]), ipilc.Carima([-0.5], [1e4])
    task = ipilc.PointToPoint([3, 6], [1.0, 2.0], 10)
    for cls in (ipilc.IPILC, oracle.IPILC):
        res = cls(small, N=2, M=1, Q=1e301).run(task, 5, plant=big, adapt=ipilc.RLS())
        assert res.adaptation["rejected"] >= 1
        assert all(np.array_equal(m.b, small.b) for m in res.models)
        plain = cls(small, N=2, M=1, Q=1e301).run(task, 5, plant=big)
        np.testing.assert_array_equal(res.errors, plain.errors)  # the gains were kept, to the bit


def test_online_adapts_as_run_does():
    res = ipilc.IPILC(MODEL).run(TASK, 10, reference="fixed", plant=FR_PLANT, adapt=ipilc.RLS())
    online = ipilc.IPILC(MODEL).online(TASK, reference="fixed", adapt=ipilc.RLS())
    np.testing.assert_array_equal(np.r_[online.model.a, online.model.b], np.r_[MODEL.a, MODEL.b])  # batch 1's
    errors, us, _ = drive(online, FR_PLANT, 10)
    assert_agree(errors, res.errors, 1e-9, "E_p")
    assert_agree(*scaled(us, res.u), 1e-9, "u")
    final = res.models[-1]  # the model of batch 10; Online.model is that of batch 11
    assert np.abs(online.model.b - final.b).max() < 1e-3
    assert online.adaptation == {"unexcited": 0, "rejected": 0, "faulty": 0}
    with pytest.raises(RuntimeError, match="state\\(\\) of an adaptive Online"):
        online.state()


def test_an_aborted_batch_teaches_nothing():
    a = ipilc.IPILC(MODEL).online(TASK, reference="fixed", adapt=ipilc.RLS())
    b = ipilc.IPILC(MODEL).online(TASK, reference="fixed", adapt=ipilc.RLS())
    ea, ua, _ = drive(a, FR_PLANT, 6)
    eb, ub, _ = drive(b, FR_PLANT, 6, abort={2: [50, 7]})
    np.testing.assert_array_equal(ea, eb)
    np.testing.assert_array_equal(ua, ub)
    np.testing.assert_array_equal(a.model.b, b.model.b)


def test_an_adaptive_run_keeps_no_state():
    res = ipilc.IPILC(MODEL).run(TASK, 3, adapt=ipilc.RLS())
    assert res.state is None and len(res.models) == 3


@pytest.mark.parametrize(
    "kw",
    [
        dict(forgetting=0.0),
        dict(forgetting=1.5),
        dict(forgetting=np.nan),
        dict(initial_covariance=0.0),
        dict(initial_covariance=np.inf),
        dict(min_information=-1.0),
    ],
)
def test_bad_settings_give_the_core_message(kw):
    with pytest.raises(ValueError) as err:
        ipilc.RLS(**kw)
    assert str(err.value).startswith(_core.message(_core.Status.adaptation))


def test_adapt_must_be_an_rls():
    with pytest.raises(TypeError, match="ipilc.RLS"):
        ipilc.IPILC(MODEL).run(TASK, 2, adapt="rls")
    with pytest.raises(TypeError):
        ipilc.RLS(forgetting="0.9")
    assert ipilc.RLS() == ipilc.RLS(
        _core.defaults["forgetting"], _core.defaults["initial_covariance"], _core.defaults["min_information"]
    )


def test_firmware_sim_adapts_as_python_does(fwsim):
    args = [
        "--a",
        "-1.5,0.7",
        "--b",
        "1,0.5",
        "--plant-b",
        "0.4,0.9",
        "--points",
        "32:6,40:8,65:-5,92:9",
        "--T",
        "100",
        "--reference",
        "fixed",
        "--adapt",
        "rls",
        "--forgetting",
        "0.95",
        "--iterations",
        "20",
    ]
    p = subprocess.run([fwsim, *args], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    errors = np.array([float(line.split()[1]) for line in p.stdout.splitlines()])
    res = ipilc.IPILC(MODEL).run(TASK, 20, reference="fixed", plant=FR_PLANT, adapt=ipilc.RLS(forgetting=0.95))
    assert_agree(errors, res.errors, 1e-9, "E_p")
    assert "firmware_sim: adapted model a = " in p.stderr and "0 estimate(s) rejected" in p.stderr
    p = subprocess.run([fwsim, *args[:-4], "--forgetting", "2"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and p.stderr.startswith("firmware_sim: " + _core.message(_core.Status.adaptation))


def test_a_lost_measurement_teaches_nothing():
    """A NaN at t in batch 3 keeps y(t, 2): batch 3's and batch 4's increments there span two batches,
    and neither is learnt from; the estimate stays as precise as without the fault."""
    truth = np.r_[FR_PLANT.a, FR_PLANT.b]
    rls = ipilc.RLS(initial_covariance=1e12)
    clean = ipilc.IPILC(MODEL).online(TASK, reference="fixed", adapt=rls)
    drive(clean, FR_PLANT, 15)
    faulty = ipilc.IPILC(MODEL).online(TASK, reference="fixed", adapt=rls)
    lost = {(2, 10), (2, 11), (2, 50)}
    drive(faulty, FR_PLANT, 15, fault=lambda k, t, y: np.nan if (k, t) in lost else y)
    assert faulty.adaptation["faulty"] == 2
    for on in (clean, faulty):
        assert np.abs(np.r_[on.model.a, on.model.b] - truth).max() < 1e-9


def test_forgetting_does_not_wind_up_under_noise():
    """lambda = 0.9 with measurement noise 1e-3 over 300 batches: the covariance stays bounded (its
    trace within that of P(0)). Without the bound (the oracle's RLS with it removed, measured once)
    the estimate winds up to b = [17.7, 13.7]; with it, it stays at [3.8, 3.5] (biased by the noise
    in the regressors, as RLS documents, but bounded)."""
    rng = np.random.default_rng(1)
    K = 300
    res = ipilc.IPILC(MODEL).run(
        TASK, K, plant=UR_PLANT, noise=rng.normal(0, 1e-3, (K, 101)), adapt=ipilc.RLS(forgetting=0.9)
    )
    b = np.array([m.b for m in res.models])
    assert np.abs(b).max() < 5
    ref = oracle.IPILC(MODEL).run(
        TASK, 30, plant=UR_PLANT, noise=rng.normal(0, 1e-3, (30, 101)), adapt=ipilc.RLS(forgetting=0.9)
    )
    mine = ipilc.IPILC(MODEL).run(
        TASK, 30, plant=UR_PLANT, noise=ref.y_measured - ref.y, adapt=ipilc.RLS(forgetting=0.9)
    )
    assert_agree(*scaled(mine.u, ref.u), 1e-9, "u with forgetting, against the oracle")
