"""The README's Python example runs as written (its C++ example: test_cmake_package.py, built three ways)."""

import pathlib
import re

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


def test_docs_are_self_contained():
    """Every relative link of the README and docs/ resolves inside the repository (a clone has nothing beside it)."""
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text()):
            if "://" in target:
                continue
            path = (page.parent / target).resolve()
            assert path.is_relative_to(ROOT) and path.exists(), f"{page.name}: link to {target}"
