"""Typing: the package ships py.typed and a stub of _core that names exactly what _core defines,
with the same parameters; mypy accepts the public API's annotations (where mypy is installed)."""

import ast
import inspect
import pathlib
import re

import pytest

import ipilc
from ipilc import _core

PACKAGE = pathlib.Path(ipilc.__file__).parent
STUB = ast.parse((PACKAGE / "_core.pyi").read_text())


def stub_names(body):
    out = {}
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            out[node.name] = node
        elif isinstance(node, ast.AnnAssign):
            out[node.target.id] = node
    return out


def test_the_package_is_typed():
    assert (PACKAGE / "py.typed").is_file()


def test_the_stub_names_what_core_defines():
    stub = {n for n in stub_names(STUB.body) if not n.startswith("_")}
    core = {n for n in dir(_core) if not n.startswith("_")}
    assert stub == core


def members(stub, cls):
    """A stub class's members with those of its stub-only bases (_Online: Online and OnlineMimo)."""
    node, out = stub[cls], {}
    for base in node.bases:
        if isinstance(base, ast.Name) and base.id in stub:
            out.update(members(stub, base.id))
    out.update(stub_names(node.body))
    return out


def pybind_parameters(func):
    """Parameter names from pybind11's signature line, e.g. 'run(a: ..., b: ...) -> dict'."""
    first = func.__doc__.splitlines()[0]
    inside = first[first.index("(") + 1 : first.rindex(")")]
    names = [p.split(":")[0].strip() for p in re.split(r",\s*(?![^\[]*\])", inside) if p.strip()]
    return [n for n in names if n != "self"]


def stub_parameters(node, method=False):
    """A stub function's parameter names as pybind11 writes them: '*' before the keyword-only ones."""
    names = [a.arg for a in node.args.args][1 if method else 0 :]
    return names + (["*"] + [a.arg for a in node.args.kwonlyargs] if node.args.kwonlyargs else [])


def test_the_stub_has_the_parameters_of_core():
    stub = stub_names(STUB.body)
    for name, node in stub.items():
        if isinstance(node, ast.FunctionDef):
            assert stub_parameters(node) == pybind_parameters(getattr(_core, name)), name
    classes = ("Online", "OnlineMimo", "Settings", "Carima", "Tuning", "Task", "Constraints", "Actuator", "RlsSettings")
    for cls in classes:
        for name, node in members(stub, cls).items():
            if isinstance(node, ast.FunctionDef) and not node.decorator_list:
                assert stub_parameters(node, method=True) == pybind_parameters(getattr(getattr(_core, cls), name)), (
                    cls,
                    name,
                )
    status = {t.target.id for t in stub["Status"].body if isinstance(t, ast.AnnAssign)} - {"__members__"}
    assert status == set(_core.Status.__members__)
    for cls in ("Online", "OnlineMimo"):
        stubbed = members(stub, cls)
        properties = {n for n, node in stubbed.items() if isinstance(node, ast.FunctionDef) and node.decorator_list}
        assert properties == {n for n, v in vars(getattr(_core, cls)).items() if isinstance(v, property)}, cls


def test_public_api_is_annotated():
    for obj in (ipilc.IPILC.run, ipilc.IPILC.online, ipilc.Online.step, ipilc.BatchResult.plot, ipilc.paper_case):
        sig = inspect.signature(obj)
        assert sig.return_annotation is not inspect.Signature.empty, obj


@pytest.mark.slow
def test_mypy_accepts_the_package():
    api = pytest.importorskip("mypy.api")
    out, err, status = api.run(["--ignore-missing-imports", "--no-error-summary", "-p", "ipilc"])
    assert status == 0, out + err
