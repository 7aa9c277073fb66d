"""Build hooks: a plan's kernels compiled ahead of time; the docs and example scenarios.

Everything else is in pyproject.toml.

The kernels a plan calls (:data:`preshape._ahead.KERNELS`) are compiled by numba's ``pycc``
into the extension module ``preshape._kernels_ahead``, with a record of the source they came
from (``<extension file>.json``) so that the package uses them only while that source is the
installed one (:mod:`preshape._ahead`). The extension is optional: if it cannot be built (no
C compiler), the build goes on and numba compiles the kernels on first use instead.

The documentation (``docs/*.md``) and the example
scenarios (``examples/scenarios/*.toml``, with ``examples/fake_robot.py`` that the command
scenario runs) have one home in the repository, where a reader looks for them; the wheel
gets a copy under ``preshape/data/`` (``docs/``, ``scenarios/``, ``fake_robot.py``), so
that ``preshape help scenario`` and ``preshape plan builtin:dda`` work without the
repository. An editable install reads them from the checkout instead
(:mod:`preshape.scenario.builtin`). ``MANIFEST.in`` puts the same files in the sdist.
"""

from __future__ import annotations

import importlib
import json
import os
import sys
import tempfile
import warnings
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
#: (glob in the repository, folder under preshape/data/ in the wheel)
SHIPPED = [
    ("docs/*.md", "docs"),
    ("examples/scenarios/*.toml", "scenarios"),
    ("examples/fake_robot.py", "."),
]


class BuildPyWithData(build_py):
    """``build_py`` that also copies :data:`SHIPPED` into ``build_lib/preshape/data/``."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):   # the checkout's own files are used
            return
        data = Path(self.build_lib) / "preshape" / "data"
        for pattern, folder in SHIPPED:
            files = sorted(ROOT.glob(pattern))
            if not files:
                raise FileNotFoundError(f"setup.py: {pattern} matches no file in {ROOT}")
            for src in files:
                dst = data / folder / src.name
                self.mkpath(str(dst.parent))
                self.copy_file(str(src), str(dst))


AHEAD = "preshape._kernels_ahead"


def compile_ahead(target: Path) -> None:
    """Compile :data:`preshape._ahead.KERNELS` into the extension file ``target``.

    Imports the kernels from this checkout's ``src`` (with the extension turned off and a
    throw-away numba cache), exports each one under :func:`preshape._ahead.symbol` with its
    listed signature, and writes the digest of every preshape module that was loaded (the
    kernels and whatever they call) beside ``target``.
    """
    os.environ["PRESHAPE_AHEAD"] = "0"
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="preshape-build-")
    sys.path.insert(0, str(ROOT / "src"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # pycc is "pending deprecation" in numba
        from numba.pycc import CC
    ahead = importlib.import_module("preshape._ahead")
    cc = CC(target.name.split(".")[0])
    cc.output_dir, cc.output_file = str(target.parent), target.name
    for module, function, signature, name in ahead.exports():
        kernel = getattr(importlib.import_module(module), function)
        cc.export(name, signature)(getattr(kernel, "jit", kernel).py_func)
    target.parent.mkdir(parents=True, exist_ok=True)
    cc.compile()
    root = ROOT / "src" / "preshape"
    files = ahead.source_files(sorted(n for n in sys.modules if n.split(".")[0] == "preshape"), root)
    record = {"files": [f.relative_to(root).as_posix() for f in files],
              "digest": ahead.source_digest(files, root)}
    Path(str(target) + ".json").write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")


class BuildExtAhead(build_ext):
    """``build_ext`` that makes :data:`AHEAD` with :func:`compile_ahead` (optional), its build
    record travelling with it (into the wheel, or back to the checkout for an editable install)."""

    def _get_output_mapping(self):
        for built, inplace in super()._get_output_mapping():
            yield built, inplace
            if Path(built).name.startswith("_kernels_ahead."):
                yield built + ".json", inplace + ".json"

    def copy_extensions_to_source(self) -> None:
        super().copy_extensions_to_source()
        for built, inplace in self._get_output_mapping():
            if built.endswith(".json") and os.path.exists(built):
                self.copy_file(built, inplace, level=self.verbose)

    def build_extension(self, ext) -> None:
        if ext.name != AHEAD:
            super().build_extension(ext)
            return
        target = Path(self.get_ext_fullpath(ext.name))
        try:
            compile_ahead(target)
        except Exception as exc:   # noqa: BLE001 -- optional: numba compiles on first use instead
            print(f"setup.py: {AHEAD} not built ({type(exc).__name__}: {exc}); the kernels will be "
                  f"compiled on first use", file=sys.stderr)


setup(cmdclass={"build_py": BuildPyWithData, "build_ext": BuildExtAhead},
      ext_modules=[Extension(AHEAD, sources=[])])
