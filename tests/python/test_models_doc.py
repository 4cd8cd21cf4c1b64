"""docs/models.md runs as written: its Python blocks, in order, in one namespace (each asserts what
it claims); the numbers its text quotes are checked here."""

import pathlib
import re

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAGE = (ROOT / "docs" / "models.md").read_text()


@pytest.fixture(scope="module")
def scope():
    pytest.importorskip("control")
    ns = {}
    for code in re.findall(r"```python\n(.*?)```", PAGE, re.S):
        exec(compile(code, "docs/models.md", "exec"), ns)
    return ns


def test_the_examples_run(scope):
    assert (scope["fit"].na, scope["fit"].nb, scope["fit"].delay) == (3, 2, 1)
    assert "ArxResult(na=3, nb=2, delay=1," in PAGE
    assert f"fit={scope['fit'].fit:.2f}%" in PAGE
    assert f"sigma={scope['fit'].sigma:.3g}" in PAGE


def test_the_quoted_numbers(scope):
    import ipilc

    learnt, fixed = scope["learnt"], scope["fixed"]
    assert f"E_p(30) = {fixed.errors[-1]:.0e}, diverging".replace("e+0", "e") in PAGE  # 6e8
    assert f"E_p(30) = {learnt.errors[-1]:.0e}".replace("e-0", "e-") in PAGE  # 1e-9
    m = learnt.models[-1]
    assert f"a=[{m.a[0]:.5f}, {m.a[1]:.5f}], b=[{m.b[0]:.5f}, {m.b[1]:.5f}]" in PAGE
    truth = np.r_[scope["real"].a, scope["real"].b]
    for c, text in ((1e4, "8e-4"), (1e12, "8e-12")):
        r = scope["ctl"].run(
            scope["task"], 30, reference="fixed", plant=scope["real"], adapt=ipilc.RLS(initial_covariance=c)
        )
        err = np.abs(np.r_[r.models[-1].a, r.models[-1].b] - truth).max()
        assert f"{err:.0e}".replace("e-0", "e-") == text


def test_the_mimo_identification_example(scope):
    text = " ".join(PAGE.split())  # the quoted numbers, wherever a line breaks
    column, run = scope["column"], scope["column_run"]
    fit = ", ".join(f"{f:.2f}%" for f in column.fit)
    assert f"delay=[[1, 3], [7, 3]], fit=[{fit}], ..." in text
    assert f"E_p {run.errors[0]:.2g} -> {run.errors[-1]:.2g}" in text
    g, truth = column.model.markov(60), scope["case"].plant.markov(60)
    assert f"within {100 * np.abs(g - truth).max() / np.abs(truth).max():.1f}% of the plant's largest" in text
    step, step_truth = np.cumsum(g, axis=0), np.cumsum(truth, axis=0)
    assert f"step response within {100 * np.abs(step - step_truth).max() / np.abs(step_truth).max():.1f}%" in text
