"""The command line: `ipilc demo` prints the stable case's convergence, the same numbers as run()."""

import subprocess
import sys

import numpy as np

import ipilc
from ipilc.__main__ import main


def test_demo_prints_the_errors_of_run(capsys):
    assert main(["demo", "--iterations", "6"]) == 0
    rows = [r for r in map(str.split, capsys.readouterr().out.splitlines()) if len(r) == 3 and r[0].isdigit()]
    case = ipilc.paper_case("stable")
    ctl = ipilc.IPILC(case.model, **case.tuning)
    ur = ctl.run(case.task, 6, initial_reference="linear").errors
    fr = ctl.run(case.task, 6, reference="fixed", initial_reference="linear").errors
    got = np.array([[float(r[1]), float(r[2])] for r in rows])
    np.testing.assert_allclose(got, np.c_[ur, fr], rtol=1e-4)  # printed with 5 significant digits (.4e)


def test_module_entry_point_and_usage_error():
    out = subprocess.run(
        [sys.executable, "-m", "ipilc", "demo", "--iterations", "2"], capture_output=True, text=True, check=True
    ).stdout
    assert "E_p updating" in out
    bad = subprocess.run([sys.executable, "-m", "ipilc", "nonsense"], capture_output=True, text=True)
    assert bad.returncode == 2 and "invalid choice" in bad.stderr


def test_bad_values_are_one_line_usage_errors():
    for args, message in [
        (["demo", "--iterations", "0"], "argument --iterations: expected an integer >= 1, got 0"),
        (["demo", "--iterations", "x"], "argument --iterations: expected an integer >= 1, got 'x'"),
        (["reproduce", "--out", "/dev/null"], "argument --out: '/dev/null' is not a directory"),
        (
            ["reproduce", "--out", "/proc/nope"],
            "argument --out: cannot make directory '/proc/nope': No such file or directory",
        ),
    ]:
        bad = subprocess.run([sys.executable, "-m", "ipilc", *args], capture_output=True, text=True)
        assert bad.returncode == 2 and bad.stdout == ""
        assert bad.stderr.splitlines()[-1].endswith(message), bad.stderr
        assert "Traceback" not in bad.stderr
