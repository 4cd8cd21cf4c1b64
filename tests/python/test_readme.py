"""The README runs as written: its Python example (python-control model to a constrained run), and
its C++ example built with its own CMakeLists.txt against the pip-installed package (the same
main.cpp is also built three ways by test_cmake_package.py). And it stays a first page."""

import os
import pathlib
import re
import subprocess

import numpy as np
import pytest

import ipilc

ROOT = pathlib.Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()


def block(lang):
    return re.search(rf"```{lang}\n(.*?)```", README, re.S).group(1)


@pytest.fixture(scope="module")
def example():
    pytest.importorskip("control")
    scope = {}
    exec(compile(block("python"), "README.md", "exec"), scope)
    return scope


def test_python_example(example, capsys):
    exec(compile(block("python"), "README.md", "exec"), {})  # once more, to see what it prints
    printed = capsys.readouterr().out.strip("[]\n").split()
    res, limits = example["res"], example["limits"]
    assert [float(x) for x in printed] == pytest.approx(res.errors[[0, 9, 29]], rel=1e-7)
    b = limits.arrays(res.task.T)
    assert np.all(res.u >= b["u_min"]) and np.all(res.u <= b["u_max"])  # the range holds exactly
    rate = np.abs(np.diff(res.u, axis=1, prepend=0.0))
    assert np.all(rate <= b["du_max"] * (1 + 1e-12))  # the slew to the rounding of an ulp
    assert res.errors[-1] < 1e-6 * res.errors[0]  # E_p falls under the limits
    assert res.faults.sum() == 0 and res.relaxed.sum() == 0


def test_python_example_limits_bind(example):
    """Without the limits the same design leaves them: the example is a constrained run, not a free one."""
    ctl, task = example["ctl"], example["task"]
    free = ipilc.IPILC(ctl.model, N=ctl.N, M=ctl.M, Q=ctl.Q, S=ctl.S).run(task, iterations=30)
    rate = np.abs(np.diff(free.u, axis=1, prepend=0.0))
    assert free.u.min() < 0.0 or free.u.max() > 2.0
    assert rate.max() > 0.3
    res = example["res"]
    assert np.isclose(res.u[-1], 0.0).any() or np.isclose(res.u[-1], 2.0).any()  # the last batch on a bound


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:Converted matrix")  # qpsolvers hands Clarabel sparse matrices: not our concern
def test_python_example_agrees_with_the_oracle(example):
    """The NumPy oracle, each sample's QP by a general solver, gives the same inputs (first 5 batches)."""
    pytest.importorskip("qpsolvers")
    ctl, task, limits, res = example["ctl"], example["task"], example["limits"], example["res"]
    ref = ipilc.oracle.IPILC(ctl.model, N=ctl.N, M=ctl.M, Q=ctl.Q, S=ctl.S, constraints=limits).run(task, 5)
    scale = np.abs(ref.u).max()
    assert np.abs(res.u[:5] - ref.u).max() <= 1e-7 * scale
    assert res.errors[:5] == pytest.approx(ref.errors, rel=1e-6)


def test_python_example_model_is_the_sampled_process(example):
    """from_control sampled the continuous model: its Markov parameters are the step response's increments."""
    control = pytest.importorskip("control")
    G, model = example["G"], example["model"]
    t = np.arange(0, 11) * model.dt
    _, step = control.step_response(G, T=t)
    assert model.markov(10) == pytest.approx(np.diff(step), rel=1e-9, abs=1e-12)
    g = model.markov(example["ctl"].N)
    assert f"Markov parameters over the horizon are {g.min():.3f} to {g.max():.2f}" in README  # 0.005 to 0.04


def cmake(*args):
    proc = subprocess.run(["cmake", *map(str, args)], capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.fail(f"cmake {' '.join(map(str, args))}: exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}")
    return proc


@pytest.mark.slow
def test_cpp_example_with_its_cmakelists(tmp_path):
    """The README's CMakeLists.txt and main.cpp, as a user would copy them, against the installed wheel."""
    cmakelists = block("cmake")
    assert re.search(r"find_package\(ipilc [0-9.]+ CONFIG REQUIRED\)", cmakelists)
    assert "target_link_libraries(app PRIVATE ipilc::ipilc)" in cmakelists
    (tmp_path / "CMakeLists.txt").write_text(cmakelists)
    (tmp_path / "main.cpp").write_text(block("cpp"))
    cmake(
        "-S",
        tmp_path,
        "-B",
        tmp_path / "b",
        f"-Dipilc_DIR={ipilc.get_cmake_dir()}",
        "-DCMAKE_IGNORE_PREFIX_PATH=/usr;/usr/local",
    )  # Eigen: the cmeel-eigen installed with ipilc
    cmake("--build", tmp_path / "b", "-j2")
    exe = tmp_path / "b" / ("app.exe" if os.name == "nt" else "app")
    lines = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split("\n")
    printed = [float(line.split()[1]) for line in lines[:30]]
    case = ipilc.paper_case("stable")
    expected = ipilc.IPILC(case.model, **case.tuning).run(case.task, 30).errors
    assert printed == pytest.approx([float(f"{e:.3e}") for e in expected], rel=1e-12)  # printed %.3e


def test_readme_is_a_first_page():
    """About 150 lines; no HTML comments; no table rows or lines a page wide; the test command is CI's."""
    lines = README.splitlines()
    assert len(lines) <= 150, len(lines)
    assert "<!--" not in README
    assert not any(line.startswith("|") for line in lines), "tables belong in docs/"
    assert max(map(len, lines)) <= 130
    assert "bash tests/run.sh\n" in README and "pip install .\n" in README
    assert 'pip install ".[control]"' in README


def test_docs_are_self_contained():
    """Every relative link of the README and docs/ resolves inside the repository (a clone has nothing beside it)."""
    for page in [ROOT / "README.md", ROOT / "BENCHMARKS.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text()):
            if "://" in target:
                continue
            path = (page.parent / target).resolve()
            assert path.is_relative_to(ROOT) and path.exists(), f"{page.name}: link to {target}"
