"""The README's examples run as written: the Python block here, the C++ block compiled with g++."""

import pathlib
import re
import shutil
import subprocess
import sysconfig

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()


def block(lang):
    return re.search(rf"```{lang}\n(.*?)```", README, re.S).group(1)


def test_python_example(capsys):
    scope = {}
    exec(compile(block("python"), "README.md", "exec"), scope)
    printed = capsys.readouterr().out.strip("[]\n").split()
    assert [float(x) for x in printed] == pytest.approx(scope["res"].errors[[0, 4, 29]], rel=1e-7)


def eigen_include():
    for d in (pathlib.Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix/include/eigen3",
              pathlib.Path("/usr/include/eigen3")):
        if (d / "Eigen/Core").exists():
            return d
    return None


def test_cpp_example(tmp_path):
    cxx = shutil.which("g++") or shutil.which("c++")
    inc = eigen_include()
    if cxx is None or inc is None:
        pytest.fail("the C++ example needs g++ and Eigen (pip install '.[test]' brings cmeel-eigen)")
    src = tmp_path / "example.cpp"
    src.write_text(block("cpp"))
    exe = tmp_path / "example"
    subprocess.run([cxx, "-std=c++17", "-O1", "-Wall", "-Wextra", "-Werror", f"-I{ROOT / 'cpp/include'}",
                    f"-I{inc}", str(src), "-o", str(exe)], check=True)
    lines = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split("\n")
    k, ep = lines[29].split()
    assert k == "30" and float(ep) < 1e-12
    import ipilc
    case = ipilc.paper_case("stable")
    expected = ipilc.IPILC(case.model, **case.tuning).run(case.task, 30).errors
    assert [float(line.split()[1]) for line in lines[:30]] == pytest.approx(
        [float(f"{e:.3e}") for e in expected], rel=1e-12)
