"""Build hook: the wheel carries the scenario format's docs and the example scenarios.

Everything else is in pyproject.toml. The documentation (``docs/*.md``) and the example
scenarios (``examples/scenarios/*.toml``, with ``examples/fake_robot.py`` that the command
scenario runs) have one home in the repository, where a reader looks for them; the wheel
gets a copy under ``preshape/data/`` (``docs/``, ``scenarios/``, ``fake_robot.py``), so
that ``preshape help scenario`` and ``preshape plan builtin:dda`` work without the
repository. An editable install reads them from the checkout instead
(:mod:`preshape.scenario.builtin`). ``MANIFEST.in`` puts the same files in the sdist.
"""

from __future__ import annotations

from pathlib import Path

from setuptools import setup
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


setup(cmdclass={"build_py": BuildPyWithData})
