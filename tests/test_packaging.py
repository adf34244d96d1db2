"""Packaging: the licence file matches the declared licence, one version, the project's
URLs and the notebooks extra."""

from __future__ import annotations

import ast
import importlib.metadata
import tomllib
from pathlib import Path

import rover

ROOT = Path(__file__).parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]


def test_licence_file_is_the_declared_bsd_3_clause():
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert PROJECT["license"] == {"text": "BSD-3-Clause"}
    assert text.startswith("BSD 3-Clause License")
    assert "Copyright (c) 2026, Screw Drive Rover developers" in text
    assert text.count("\n\n") >= 6 and "Neither the name of the copyright holder" in text
    assert PROJECT["authors"] == [{"name": "Screw Drive Rover developers"}]


def test_one_version_read_by_pyproject_from_the_package():
    assert "version" not in PROJECT and PROJECT["dynamic"] == ["version"]
    tool = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert tool["dynamic"]["version"] == {"attr": "rover.__version__"}
    # a literal, so that setuptools reads it without importing the package
    tree = ast.parse((ROOT / "rover" / "__init__.py").read_text())
    (literal,) = [n.value.value for n in tree.body if isinstance(n, ast.Assign)
                  and [t.id for t in n.targets] == ["__version__"]]
    assert literal == rover.__version__
    parts = rover.__version__.split(".")
    assert len(parts) == 3 and all(p.isdigit() for p in parts)
    assert importlib.metadata.version("screw-rover") == rover.__version__  # the install


def test_project_urls_and_notebooks_extra():
    assert set(PROJECT["urls"]) >= {"Homepage", "Documentation", "Source", "Issues"}
    assert all(url.startswith("https://") for url in PROJECT["urls"].values())
    extra = PROJECT["optional-dependencies"]["notebooks"]
    assert any(d.startswith("jupyterlab") for d in extra)
    assert any(d.startswith("ipykernel") for d in extra)
    assert "pip install -e '.[notebooks]'" in (ROOT / "README.md").read_text(encoding="utf-8")
