"""Lazy package namespaces: a package's public names loaded from their module on first use.

A subpackage's ``__init__`` names what it exports and from which of its modules; importing
the package then imports none of them, and ``package.Name`` (or ``from package import
Name``) imports the one module that defines it. A command that needs one stage of the
pipeline therefore loads that stage only: ``preshape plan`` of a planar arm does not load
the learning stack, the MuJoCo and Pinocchio models or the smooth solver (PEP 562).
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from typing import Any


def lazy_namespace(package: str, exports: dict[str, tuple[str, ...]]
                   ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """A package's module ``__getattr__`` and ``__dir__`` loading its names on first use.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    exports : dict of str to tuple of str
        Module of the package (relative name, e.g. ``"simulated"``) -> the public names it
        exports through the package. A name that is also the name of one of its modules
        (``timeopt.solve``) is imported eagerly instead: importing the module binds it.

    Returns
    -------
    (callable, callable)
        ``__getattr__(name)``, which imports the module of ``name``, keeps the value in the
        package's namespace (later accesses are plain attribute lookups) and returns it,
        raising AttributeError for any other name; and ``__dir__()``.
    """
    where = {name: module for module, names in exports.items() for name in names}
    clash = sorted(set(where) & set(exports))
    if clash:   # importing the module would bind its name to the module, not to the export
        raise ValueError(f"{package}: {', '.join(clash)}: a name of its own module is imported "
                         "eagerly, not lazily")

    def __getattr__(name: str) -> Any:
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(where))

    return __getattr__, __dir__
