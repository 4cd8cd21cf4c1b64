"""`import ipilc` is the library, not its lab (issue 22): it imports neither matplotlib nor
scipy.signal, nor the oracle, the baselines, the benchmarks or the paper's reproduction; the tools
are attributes of the package, imported on first use."""

import json
import subprocess
import sys

NOT_ON_IMPORT = ("matplotlib", "scipy.signal", "ipilc.oracle", "ipilc.baselines", "ipilc.reproduce", "ipilc.bench")
ON_USE = ("analysis", "baselines", "disturbances", "identify", "oracle")


def python(code: str):
    """What `code` prints as JSON, run by a fresh interpreter (this one has imported everything)."""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_import_ipilc_leaves_out_the_lab_and_the_heavy_imports():
    modules = python("import ipilc, sys, json; print(json.dumps(sorted(sys.modules)))")
    loaded = [m for m in modules if any(m == name or m.startswith(name + ".") for name in NOT_ON_IMPORT)]
    assert not loaded, loaded


def test_the_tools_are_attributes_imported_on_first_use():
    got = python(
        "import ipilc, sys, json; before = [n for n in ipilc._SUBMODULES if 'ipilc.' + n in sys.modules]; "
        "mods = {n: getattr(ipilc, n).__name__ for n in ipilc._SUBMODULES}; "
        "from ipilc import baselines; from ipilc.oracle import IPILC; "
        "print(json.dumps({'before': before, 'mods': mods, 'dir': [n for n in ipilc._SUBMODULES if n in dir(ipilc)], "
        "'same': baselines is ipilc.baselines, 'oracle': IPILC.__module__}))"
    )
    assert set(ON_USE) == set(got["mods"]) == set(got["dir"])
    assert got["mods"] == {n: f"ipilc.{n}" for n in ON_USE}
    assert "oracle" not in got["before"] and "baselines" not in got["before"]
    assert got["same"] and got["oracle"] == "ipilc.oracle"


def test_an_unknown_attribute_is_an_attribute_error():
    got = python("import ipilc, json\ntry:\n    ipilc.nope\nexcept AttributeError as e:\n    print(json.dumps(str(e)))")
    assert got == "module 'ipilc' has no attribute 'nope'"
