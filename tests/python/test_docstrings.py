"""Every public name has a numpydoc docstring that documents each of its parameters (as
python-control's docstrings_test does), and the docstrings' examples run as doctests."""

import dataclasses
import doctest
import inspect

import pytest
from numpydoc.docscrape import ClassDoc, FunctionDoc

import ipilc
from ipilc import analysis, baselines, controller, disturbances, identify, model

MODULES = [ipilc, baselines, disturbances, analysis, identify]


def public_api():
    """(qualified name, object) for every public function, class and public method or property."""
    seen = {}
    for module in MODULES:
        for name in module.__all__:
            obj = getattr(module, name)
            if inspect.ismodule(obj) or not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue
            if getattr(obj, "__module__", "").split(".")[0] != "ipilc" or obj.__module__ == "ipilc._core":
                continue
            seen[f"{obj.__module__}.{obj.__qualname__}"] = obj
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    if attr.startswith("_") or not (inspect.isfunction(member) or isinstance(member, property)):
                        continue
                    seen[f"{obj.__module__}.{obj.__qualname__}.{attr}"] = member
    return sorted(seen.items())


API = public_api()


def parameters(obj):
    if isinstance(obj, property) or (inspect.isclass(obj) and issubclass(obj, Exception)):
        return []  # a property takes none; an exception takes its message
    try:
        sig = inspect.signature(obj)  # a class: its constructor's (a dataclass's or named tuple's: the fields)
    except (TypeError, ValueError):
        return []
    return [p for p in sig.parameters if p not in ("self", "cls") and not p.startswith("_")]


def documented(obj):
    """The names in the Parameters section; for a dataclass or named tuple, whose constructor takes
    its fields, the Attributes section too."""
    if isinstance(obj, property):
        return []
    if not inspect.isclass(obj):
        docs, sections = [FunctionDoc(obj)], ["Parameters"]
    else:
        docs, sections = [ClassDoc(obj)], ["Parameters"]
        if dataclasses.is_dataclass(obj) or hasattr(obj, "_fields"):  # fields: in Attributes, a base's too
            sections.append("Attributes")
            docs += [ClassDoc(c) for c in obj.__mro__[1:] if dataclasses.is_dataclass(c)]
    names = []
    for i, doc in enumerate(docs):
        for section in sections if i == 0 else ["Attributes"]:
            for p in doc[section]:
                names += [n.strip() for n in p.name.split(",")]
    return names


def test_the_api_is_there():
    names = [n for n, _ in API]
    for expected in (
        "ipilc.controller.IPILC.run",
        "ipilc.model.Carima",
        "ipilc.results.BatchResult.plot",
        "ipilc.baselines.GradientP2P",
        "ipilc.disturbances.white",
        "ipilc.get_cmake_dir",
    ):
        assert expected in names


@pytest.mark.parametrize("name, obj", API, ids=[n for n, _ in API])
def test_documented(name, obj):
    doc = inspect.getdoc(obj.fget if isinstance(obj, property) else obj)
    assert doc and len(doc.strip()) > 10, f"{name} has no docstring"
    missing = [p for p in parameters(obj) if p not in documented(obj)]
    assert not missing, f"{name}: parameters not in its Parameters section: {missing}"
    if not (inspect.isclass(obj) and issubclass(obj, Exception)):
        extra = [p for p in documented(obj) if p not in parameters(obj)]
        assert not extra, f"{name}: documents parameters it does not take: {extra}"


@pytest.mark.parametrize(
    "module", [ipilc, model, controller, baselines, disturbances, analysis, identify], ids=lambda m: m.__name__
)
def test_examples_run(module):
    finder = doctest.DocTestFinder()
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    globs = {**vars(ipilc), **vars(module), "np": __import__("numpy")}
    for test in finder.find(module, globs=globs):
        runner.run(test)
    assert runner.tries > 0, f"no example ran in {module.__name__}"
    assert runner.failures == 0, f"{runner.failures} failing example(s) in {module.__name__}"


def test_the_main_entry_points_have_examples():
    for obj in (ipilc.Carima, ipilc.PointToPoint, ipilc.IPILC, ipilc.IPILC.run, ipilc.IPILC.online):
        assert FunctionDoc(obj)["Examples"] if not inspect.isclass(obj) else ClassDoc(obj)["Examples"], obj
