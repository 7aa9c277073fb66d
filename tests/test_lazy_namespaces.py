"""The subpackages' lazy namespaces (``preshape._lazy``): every exported name resolves to the
object its module defines, and a plan of the DDA loads only the stages it uses."""

from __future__ import annotations

import ast
import importlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

from preshape._lazy import lazy_namespace

PKG = Path(__file__).resolve().parents[1] / "src" / "preshape"
SUBPACKAGES = sorted(p.parent.name for p in PKG.glob("*/__init__.py"))


def _exports(package: str) -> dict[str, str]:
    """Name -> defining module of every ``from .module import name`` in the package's
    ``__init__`` (its TYPE_CHECKING block for a lazy one), read from the source."""
    tree = ast.parse((PKG / package / "__init__.py").read_text())
    out = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module:
            for alias in node.names:
                out[alias.asname or alias.name] = f"preshape.{package}.{node.module}"
    return out


@pytest.mark.parametrize("package", SUBPACKAGES)
def test_every_exported_name_is_its_modules_object(package):
    pkg = importlib.import_module(f"preshape.{package}")
    exports = _exports(package)
    for name in getattr(pkg, "__all__", ()):
        assert name in dir(pkg)
        value = getattr(pkg, name)
        if name in exports:
            assert value is getattr(importlib.import_module(exports[name]), name), name


@pytest.mark.parametrize("package", SUBPACKAGES)
def test_unknown_name_is_an_attribute_error(package):
    pkg = importlib.import_module(f"preshape.{package}")
    with pytest.raises(AttributeError, match="has no attribute 'nonexistent'"):
        pkg.nonexistent  # noqa: B018


def test_a_name_of_its_own_module_is_refused():
    with pytest.raises(ValueError, match="solve: a name of its own module"):
        lazy_namespace("preshape.timeopt", {"solve": ("solve",)})


def test_a_name_shadowing_its_module_stays_the_function():
    # timeopt.solve and scenario.load are imported eagerly: importing their module after the
    # package must not rebind the package's name to the module
    code = ("import importlib, json, preshape.timeopt as t, preshape.scenario as s; "
            "importlib.import_module('preshape.timeopt.solve'); "
            "importlib.import_module('preshape.scenario.load'); "
            "print(json.dumps([callable(t.solve), callable(s.load)]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout) == [True, True]


#: Modules a second-order plan of a planar arm in simulation has no use for.
NOT_FOR_A_PLAN = ("preshape.learning.search", "preshape.learning.identification",
                  "preshape.preshaping.shape", "preshape.metrics", "preshape.plants.mujoco_plant",
                  "preshape.plants.mujoco_arm", "preshape.robots.pinocchio_robot",
                  "preshape.robots.rigid_body", "preshape.timeopt.smooth", "preshape.paths.tool",
                  "preshape.plotting", "preshape.plants.kernels", "matplotlib", "mujoco",
                  "pinocchio")


def test_a_plan_of_the_dda_loads_only_what_it_uses(tmp_path):
    out_csv = tmp_path / "plan.csv"
    code = ("import json, sys; from preshape.cli import main; "
            f"main(['plan', 'builtin:dda', '--out', {str(out_csv)!r}]); "
            f"print(json.dumps([m for m in {NOT_FOR_A_PLAN!r} if m in sys.modules]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out_csv.is_file()
    assert json.loads(out.stdout.splitlines()[-1]) == []
