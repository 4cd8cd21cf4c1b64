"""docs/tuning.md runs as written: its Python blocks, in order, in one namespace (each asserts what it
claims); the numbers its text quotes are checked here."""

import pathlib
import re

import numpy as np
import pytest

import ipilc
from ipilc import analysis

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAGE = (ROOT / "docs" / "tuning.md").read_text()


@pytest.fixture(scope="module")
def scope():
    ns = {}
    for code in re.findall(r"```python\n(.*?)```", PAGE, re.S):
        exec(compile(code, "docs/tuning.md", "exec"), ns)
    return ns


@pytest.mark.slow
def test_the_quoted_numbers(scope):
    assert repr(scope["cert"]) in PAGE
    assert f"{scope['cert'].iterations_to()} batches to E_p <= 1e-6" in PAGE
    best = scope["best"]
    assert (best.ctl.N, best.ctl.M, float(best.ctl.S[0, 0]), best.lambda0) == (4, 3, 1e-4, -1.2)
    assert f"{best.certificate.rho:.4f}" in PAGE
    fast, robust = scope["fast"], scope["robust"]
    assert f"rho={fast.rho:.5f}" in PAGE and f"worst plant {fast.worst} of {len(fast.cases)}" in PAGE
    assert (robust.ctl.N, robust.ctl.M, float(robust.ctl.S[0, 0]), robust.lambda0) == (8, 1, 0.1, -1.2)
    assert f"rho <= {robust.certificate.rho:.3f}" in PAGE and f"norm <= {robust.certificate.norm:.3f}" in PAGE
    with pytest.warns(UserWarning, match="not monotone"):
        fastest = analysis.tune(
            scope["model"],
            scope["task"],
            plants=scope["plants"],
            require=None,
            N=[2, 4, 8, 16],
            M=[1, 3],
            S=[1, 1e-1, 1e-2, 1e-3, 1e-4],
            lambda0=[-0.5, -0.8, -1.0, -1.2],
        )
    assert f"rho {fastest.certificate.rho:.3f}) has `||W||_2` = {fastest.certificate.norm:.2g}" in PAGE
    quick, safe = scope["quick"], scope["safe"]
    c = quick.certificate
    assert (quick.ctl.N, quick.ctl.M, float(quick.ctl.S[0, 0]), quick.lambda0) == (5, 1, 0.01, -0.5)
    assert f"rho {c.rho:.3f}, norm {c.norm:.3g}" in PAGE and f"# {c.peak_input():.0f}: the heater" in PAGE
    c = safe.certificate
    assert (safe.ctl.N, safe.ctl.M, float(safe.ctl.S[0, 0]), safe.lambda0) == (10, 1, 0.1, -1.0)
    assert f"rho {c.rho:.3f}, norm {c.norm:.3f}" in PAGE and f"# {c.peak_input():.1f}: within" in PAGE
    assert f"# {max(r['E_p'] for r in safe.simulated):.2g} after 30" in PAGE
    assert "Q G'G = " + f"{5 * np.sum(scope['model'].markov(4) ** 2):.2f} S" in PAGE
    assert "g_1..g_4 = " + ", ".join(f"{g:.3g}" for g in scope["model"].markov(4)) in PAGE


def test_the_transient_example():
    model, plant = ipilc.Carima([-1.5, 0.7], [0.0, 1.0, 0.5]), ipilc.Carima([-1.5, 0.7], [1.0, 0.5])
    stable = ipilc.paper_case("stable")
    cert = ipilc.analysis.convergence(ipilc.IPILC(model), stable.task, plant=plant)
    assert f"rho = {cert.rho:.2f}" in PAGE and 1e21 <= cert.norm < 3e21  # "||W|| ~ 1e21"
    assert 1e36 < cert.predicted(1)[0] < 1e37  # "E_p first climbs to 1e36"
    rho = ipilc.analysis.convergence(ipilc.IPILC(stable.model, **stable.tuning), stable.task, lambda0=-1.3).rho
    assert rho <= min(
        ipilc.analysis.convergence(ipilc.IPILC(stable.model, **stable.tuning), stable.task, lambda0=lam).rho
        for lam in (-1.5, -1.1, -0.8)
    )  # "near -1.3"


def test_the_accuracy_numbers():
    """The numbers of "How accurate is rho": case 1 (FR) against the oracle's map and NumPy's LAPACK,
    where Fig. 8 marks rho as not determined, and the transient example's rho_error."""
    from test_analysis import eigenvalue_condition, oracle_map

    from ipilc import reproduce
    from ipilc.bench import scaled_task

    flat = " ".join(PAGE.split())  # the page's text, whatever its line breaks
    case1, case2 = ipilc.paper_case("unstable"), ipilc.paper_case("stable")
    ctl = ipilc.IPILC(case1.model, **case1.tuning)
    fr = analysis.convergence(ctl, case1.task, "fixed")
    # rho's digits are the LAPACK build's (not determined): the page quotes one build's, and every
    # construction and LAPACK must agree with them to rho_error; the norm's digits are exact.
    W = oracle_map(ctl, case1.model, case1.task, "fixed", case1.lambda0)
    rhos = [fr.rho, np.abs(ipilc._core.spectrum(W)["eigenvalues"]).max()]
    rhos += [np.abs(np.linalg.eigvals(V)).max() for V in (W, fr.W)]
    quoted = [0.7325, 0.7329, 0.7237]
    for q in quoted:
        assert f"{q:.4f}" in flat
    assert max(abs(a - b) for a in rhos for b in quoted) <= fr.rho_error
    assert f"# False True {fr.norm:.6f}" in PAGE and f"the norm is {fr.norm:.6f} in all four" in flat
    assert 1e15 < eigenvalue_condition(fr.W) < 1e17 and 1e13 < fr.rho_condition < 1e14  # "about 1e16", "1e13"
    assert 0.5 < fr.rho_error < 2  # "about 1"

    def e(x, digits):
        return f"{x:.{digits}e}".replace("e+", "e").replace("e-0", "e-").replace("e0", "e")

    ur = {lam: analysis.convergence(ctl, case1.task, lambda0=lam) for lam in reproduce.CERT_LAMBDAS}
    loose = [lam for lam, c in ur.items() if not c.rho_determined]
    assert np.allclose(loose, [-1.95, -1.9, -1.85, -0.15, -0.1, -0.05])
    assert f"(rho_error {e(ur[reproduce.CERT_LAMBDAS[23]].rho_error, 1)} at -0.8)" in flat
    ctl2 = ipilc.IPILC(case2.model, **case2.tuning)
    assert all(analysis.convergence(ctl2, case2.task, lambda0=lam).rho_determined for lam in reproduce.CERT_LAMBDAS)
    heat = analysis.convergence(ipilc.IPILC(case2.model, N=4, M=3, Q=5.0, S=500.0), case2.task, lambda0=-1.9)
    assert heat.rho_determined is False and f"rho {heat.rho:.4f}, rho_error about 0.004" in flat
    assert 0.002 < heat.rho_error < 0.008
    model, plant = ipilc.Carima([-1.5, 0.7], [0.0, 1.0, 0.5]), ipilc.Carima([-1.5, 0.7], [1.0, 0.5])
    errors = [
        analysis.convergence(ipilc.IPILC(model), scaled_task(case2, T), plant=plant).rho_error for T in (100, 200, 400)
    ]
    assert (
        "`rho_error` "
        + ", ".join(f"1e{int(np.floor(np.log10(x)))}" for x in errors[:2])
        + f" and 1e{int(np.floor(np.log10(errors[2])))}"
        in flat
    )


def test_the_mimo_numbers(scope):
    """The section on several outputs: the Wood-Berry certificates and tune's pick, as quoted."""
    ur, fr, steady = scope["ur"], scope["fr"], scope["steady"]
    for cert in (ur, fr):
        assert f"rho={cert.rho:.6g}, norm={cert.norm:.4g}" in PAGE and f"worst plant {cert.worst} of 17" in PAGE
    assert f"rho <= {steady.certificate.rho:.3f}, norm <= {steady.certificate.norm:.3f}" in PAGE
    t = steady.table
    assert t.iterations[0] == 25 and t.iterations[1] == 52 and round(t.norm[3]) == 92 and f"{t.norm[0]:.2f}" == "1.10"
