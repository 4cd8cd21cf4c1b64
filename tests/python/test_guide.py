"""The user guide in docs/ runs as written: the Python blocks of each page, in order, in one namespace
per page (each block asserts what it claims); the numbers the pages quote are checked here; the
firmware example of docs/embedded.md compiles and runs against the headers. docs/models.md and
docs/tuning.md have their own tests (test_models_doc.py, test_tuning_doc.py)."""

import os
import pathlib
import re
import shutil
import subprocess
import sysconfig

import numpy as np
import pytest

import ipilc

ROOT = pathlib.Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
GUIDE = ["getting-started.md", "constraints.md", "embedded.md", "reproduction.md", "testing.md", "mimo.md"]
# Pages whose Python blocks run elsewhere, or are fragments (a plant's recorded data, a restart).
ELSEWHERE = {"models.md": "test_models_doc.py", "tuning.md": "test_tuning_doc.py", "operations.md": "fragments"}


def text(page):
    return (DOCS / page).read_text()


def blocks(page, lang="python"):
    return re.findall(rf"```{lang}\n(.*?)```", text(page), re.S)


def run_page(page):
    ns = {}
    for code in blocks(page):
        exec(compile(code, f"docs/{page}", "exec"), ns)
    return ns


@pytest.fixture(scope="module")
def getting_started():
    return run_page("getting-started.md")


@pytest.fixture(scope="module")
def constraints():
    return run_page("constraints.md")


def test_every_guide_page_is_in_the_toctree():
    index = text("index.md")
    for page in [*GUIDE, *ELSEWHERE]:
        assert re.search(rf"^{re.escape(page[:-3])}$", index, re.M), f"{page} is not in docs/index.md"


def test_every_python_block_of_the_docs_runs_somewhere():
    """A new page with Python blocks needs a test: here (GUIDE) or its own (ELSEWHERE)."""
    with_blocks = {p.name for p in DOCS.glob("*.md") if blocks(p.name)}
    assert with_blocks <= set(GUIDE) | set(ELSEWHERE), with_blocks - set(GUIDE) - set(ELSEWHERE)
    assert blocks("getting-started.md") and blocks("constraints.md")


def test_mimo_page_runs():
    """docs/mimo.md's Wood-Berry example: the same column as the core's named case."""
    ns = run_page("mimo.md")
    wb = ipilc._core.wood_berry()
    assert np.allclose(ns["model"]._stacked_a(), wb["a"], rtol=1e-15, atol=0)
    assert np.allclose(ns["model"]._stacked_b(), wb["b"], rtol=1e-15, atol=0)
    assert np.allclose(ns["column"]._stacked_a(), wb["plant_a"], rtol=1e-15, atol=0)
    assert np.allclose(ns["column"]._stacked_b(), wb["plant_b"], rtol=1e-15, atol=0)


def test_getting_started(getting_started, capsys):
    ns = getting_started
    res, errors = ns["res"], ns["errors"]
    assert res.errors[-1] < 1e-12 * res.errors[0]
    assert np.array_equal(errors, res.errors[:3])  # Online's numbers are run()'s
    assert ns["more"].k.tolist() == [31, 32, 33, 34, 35]
    assert ns["message"].endswith("got 0.3")  # the value, after the core's words


def test_getting_started_lists_every_option_of_run():
    """The list of run()'s options is the signature's (no option left out, none invented)."""
    import inspect

    page = text("getting-started.md")
    section = page[page.index("its options, each with a") : page.index("## What a run returns")]
    params = set(inspect.signature(ipilc.IPILC.run).parameters) - {"self", "task", "iterations"}
    listed = set(re.findall(r"`(\w+)=", section))
    assert params == listed, (params - listed, listed - params)


def test_constraints_quoted_numbers(constraints):
    ns = constraints
    page = text("constraints.md")
    assert f"# {ns['peak']:.2f}: the unconstrained input's peak" in page
    assert not np.allclose(ns["res"].u, ns["free"].u)  # the bounds bind
    assert ns["res"].faults.sum() == 0
    ratio = np.abs(ns["wound"].u_commanded).max() / ns["sat"]
    assert f"{ratio:.0f} times the limit by batch 30" in page
    from ipilc import reproduce

    assert f"{reproduce.LIMIT_AMPLITUDE * ns['top']:.3f}" == f"{ns['sat']:.3f}"  # "as Fig. 7: 90 % of the peak"
    assert f"# {ns['top']:.3f}, {ns['step']:.3f}" in page
    assert reproduce.LIMIT_RATE == 0.6 and reproduce.LIMIT_ITERATIONS == 60  # "Fig. 7's runs"
    assert f"E_p stops at {ns['bounded'](0.85).errors[-1]:.3f}" in page
    case = ns["case"]
    needed = reproduce._needed_amplitude(case.model, case.task, 0.6 * ns["step"])
    assert f"they need |u| up to {needed:.3f}, no more" in page and needed < 0.85 * ns["top"]


def test_constraints_the_lifted_baseline_meets_what_ipilc_does_not(constraints):
    """At 85 % of the peak the lifted QP meets the points by batch 30 ("E_p < 1e-20 by batch 30")."""
    pytest.importorskip("qpsolvers")
    ns = constraints
    top, step, case = ns["top"], ns["step"], ns["case"]
    c = ipilc.Constraints(u_min=-0.85 * top, u_max=0.85 * top, du_max=0.6 * step)
    from ipilc import baselines

    assert baselines.ConstrainedNormOptimalP2P(case.model, c).run(case.task, 30).errors[-1] < 1e-20


def test_constraints_online_learns_the_applied_input(constraints):
    """The per-sample example: the memory holds the saturated input, and the next batch starts from it."""
    online, limit = constraints["online"], constraints["limit"]
    assert np.abs(online.u).max() <= limit
    assert np.isclose(np.abs(online.u), limit).any()  # the actuator did saturate


def compiler():
    cxx = os.environ.get("CXX") or shutil.which("g++") or shutil.which("c++")
    if cxx is None:
        pytest.skip("no C++ compiler")
    return cxx


def eigen_include():
    for d in (
        pathlib.Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "include" / "eigen3",
        pathlib.Path("/usr/include/eigen3"),
    ):
        if (d / "Eigen" / "Core").is_file():
            return d
    pytest.skip("no Eigen headers")


@pytest.mark.slow
def test_the_firmware_example_compiles_and_runs(tmp_path):
    """docs/embedded.md's interrupt handler, with the firmware's I/O stubbed: 30 batches of the paper's
    case 2 through the handler alone, against the plant, give the Python package's E_p in float."""
    (code,) = blocks("embedded.md", "cpp")
    stubs = """#include <cstdio>
static float plant_y[2], plant_u[2];                      // the paper's case 2, A y = B u, from rest
static float read_adc() { return plant_y[0]; }
static void write_dac(float u) {
  const float y = 1.5f * plant_y[0] - 0.7f * plant_y[1] + 1.0f * u + 0.5f * plant_u[0];
  plant_y[1] = plant_y[0]; plant_y[0] = y; plant_u[1] = plant_u[0]; plant_u[0] = u;
}
static void report(float e) {
  std::printf("%.9g\\n", double(e));
  plant_y[0] = plant_y[1] = plant_u[0] = plant_u[1] = 0.0f;
}
static void fault() { std::printf("setup failed\\n"); }
"""
    main = """
int main() {
  controller_init();
  for (int i = 0; i < 30 * (T + 1); ++i) TIM2_IRQHandler();
}
"""
    src = tmp_path / "firmware.cpp"
    src.write_text(stubs + code + main)
    exe = tmp_path / "firmware"
    subprocess.run(
        [
            compiler(),
            "-std=c++17",
            "-O1",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-fno-exceptions",
            "-fno-rtti",
            f"-I{ipilc.get_include()}",
            "-isystem",
            str(eigen_include()),
            str(src),
            "-o",
            str(exe),
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()
    case = ipilc.paper_case("stable")
    expected = ipilc.IPILC(case.model, **case.tuning).run(case.task, 30, dtype=np.float32).errors
    assert len(out) == 30
    assert np.allclose(np.sqrt([float(x) for x in out]), np.sqrt(expected), rtol=1e-4, atol=1e-5)


def test_reproduction_table_is_the_readme_table_of_the_paper_claims():
    """The E_p table of docs/reproduction.md has every case and method, each row k = 1..30."""
    rows = re.findall(
        r"^\| (.+?) \| (IPILC-UR|IPILC-FR|gradient P2P|norm-optimal P2P) \|((?: \S+ \|){5})$",
        text("reproduction.md"),
        re.M,
    )
    assert len(rows) == 18
    assert all(len(r[2].split("|")) == 6 for r in rows)


def test_testing_page_says_what_the_test_command_runs():
    page = text("testing.md")
    script = (ROOT / "tests" / "run.sh").read_text()
    for step in ("tests/packaging.sh", "apt-get", "sphinx", "pytest", "IPILC_SANITIZE", "IPILC_EMBEDDED"):
        assert step in script, step  # still what tests/run.sh does
    for said in ("tests/packaging.sh", "apt-get", "Sphinx", "pytest", "Sanitizer", "embedded"):
        assert said in page, said
