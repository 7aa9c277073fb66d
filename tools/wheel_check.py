"""Build preshape's wheel and use it as a pip user would, outside the checkout.

    .venv/bin/python tools/wheel_check.py [--python PYTHON] [--keep]

1. ``python -m build --sdist`` of a copy of the checkout (nothing is written into the
   checkout, which the tests may be using), in a temporary folder outside it;
2. a fresh venv there (of ``--python``, default this interpreter); its ``pip wheel`` builds
   the wheel from the sdist (MANIFEST.in is checked too; the wheel carries the kernels
   compiled ahead for that Python), which must hold the robot models, the shipped
   scenarios, the docs (``preshape/data/``) and the compiled-ahead kernels; ``pip
   install`` the wheel (core dependencies only: no extra);
3. from a working folder there, with an empty kernel cache (the venv's own): ``preshape
   list``, ``help scenario``, then ``plan``, ``shape``, ``run`` and ``learn`` (budget 3) on
   ``builtin:dda``, and ``plan`` of a scenario printed by ``preshape list dda`` into the
   working folder; the wheel's compiled-ahead kernels must be used (``preshape._ahead``),
   so the first ``plan`` compiles nothing, and the first command that compiles (``run``:
   the plant's kernels) must print its one-line notice;
4. ``pip install`` the wheel's ``plot`` extra and ``preshape demo --quick``, checked by
   ``tools/check_demo.py``.

Each step's time is printed; any failure prints the command, its output and exits 1.
The interpreter running this script needs ``build`` (the ``test`` extra).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: files the wheel must carry (besides the code)
WHEEL_DATA = ["preshape/py.typed", "preshape/data/ur5e.xml", "preshape/data/ur5e.urdf",
              "preshape/data/serial3.xml", "preshape/data/planar_two_link.xml",
              "preshape/data/scenarios/dda.toml", "preshape/data/scenarios/ur5e_line.toml",
              "preshape/data/fake_robot.py", "preshape/data/docs/scenario.md"]
NOTICE = "compiling numerical kernels on first use"


class Failed(Exception):
    pass


def run(argv: list, *, cwd: Path, env: dict, label: str) -> subprocess.CompletedProcess:
    t0 = time.perf_counter()
    r = subprocess.run([str(a) for a in argv], cwd=cwd, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise Failed(f"{label}: exit status {r.returncode} after {dt:.1f} s\n$ {' '.join(map(str, argv))}\n"
                     f"--- stdout\n{r.stdout[-4000:]}\n--- stderr\n{r.stderr[-4000:]}")
    print(f"  {dt:6.1f} s  {label}", flush=True)
    return r


def check(cond: bool, msg: str) -> None:
    if not cond:
        raise Failed(msg)


def wheel_check(tmp: Path, python: str) -> None:
    # a clean environment: nothing from the checkout on the path, numba's default cache
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR", "VIRTUAL_ENV", "PYTHONHOME")}
    dist, work, source = tmp / "dist", tmp / "work", tmp / "source"
    work.mkdir()
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(
        ".git", ".venv*", "build", "dist", "*.egg-info", "__pycache__", ".*_cache", "demo-output",
        "*.so", "_kernels_ahead*.json"))
    run([sys.executable, "-m", "build", "--sdist", "--outdir", dist, source], cwd=tmp, env=env,
        label="python -m build --sdist")
    sdists = sorted(dist.glob("preshape-*.tar.gz"))
    check(len(sdists) == 1, f"expected one sdist in {dist}, found {sdists}")
    venv = tmp / "venv"
    run([python, "-m", "venv", venv], cwd=tmp, env=env, label=f"fresh venv ({python})")
    py = venv / "bin" / "python"
    exe = venv / "bin" / "preshape"
    # the wheel from the sdist by the venv's own interpreter: it carries compiled kernels, so
    # it is for that Python and platform (an isolated build with numba, as pip does it)
    run([py, "-m", "pip", "wheel", "--quiet", "--no-deps", "--wheel-dir", dist, sdists[0]], cwd=tmp,
        env=env, label="pip wheel (from the sdist, the compiled-ahead kernels included)")
    wheels = sorted(dist.glob("preshape-*.whl"))
    check(len(wheels) == 1, f"expected one wheel in {dist}, found {wheels}")
    wheel = wheels[0]
    names = set(zipfile.ZipFile(wheel).namelist())
    missing = [n for n in WHEEL_DATA if n not in names]
    check(not missing, f"{wheel.name} lacks {missing}")
    check(not [n for n in names if "__pycache__" in n or n.endswith((".nbi", ".nbc"))],
          f"{wheel.name} carries caches")
    ahead = [n for n in names if n.startswith("preshape/_kernels_ahead.")]
    check(len(ahead) == 2 and not wheel.name.endswith("-none-any.whl"),
          f"{wheel.name}: expected a platform wheel with the compiled-ahead kernels and their "
          f"build record, found {ahead}")

    run([py, "-m", "pip", "install", "--quiet", wheel], cwd=tmp, env=env,
        label=f"pip install {wheel.name} (no extra)")
    where = run([py, "-c", "import preshape; print(preshape.__file__)"], cwd=work, env=env,
                label="import preshape").stdout.strip()
    check(Path(where).is_relative_to(venv), f"preshape imported from {where}, not from {venv}")
    state = run([py, "-c", "import preshape.timeopt._segments, preshape._ahead as a; print(*a.status())"],
                cwd=work, env=env, label="compiled-ahead kernels").stdout.strip()
    check(state.startswith("loaded "), f"compiled-ahead kernels not used: {state}")

    out = run([exe, "list"], cwd=work, env=env, label="preshape list").stdout
    check("builtin:dda " in out and "builtin:ur5e " in out, f"preshape list:\n{out}")
    out = run([exe, "help", "scenario"], cwd=work, env=env, label="preshape help scenario").stdout
    check(out == (ROOT / "docs" / "scenario.md").read_text(),
          "preshape help scenario is not docs/scenario.md")

    r = run([exe, "plan", "builtin:dda", "--out", "plan.csv"], cwd=work, env=env,
            label="preshape plan builtin:dda (empty kernel cache)")
    check(NOTICE not in r.stderr, f"cold plan compiled (its kernels are compiled ahead):\n{r.stderr}")
    r = run([exe, "plan", "builtin:dda", "--out", "plan.csv"], cwd=work, env=env,
            label="preshape plan builtin:dda (warm)")
    check(NOTICE not in r.stderr, f"warm plan: a compile notice:\n{r.stderr}")
    run([exe, "shape", "plan.csv", "--controller", "dda_paper", "--scenario", "builtin:dda",
         "--out", "ref.csv"], cwd=work, env=env, label="preshape shape")
    r = run([exe, "run", "builtin:dda", "--reference", "ref.csv", "--out", "run.csv"], cwd=work, env=env,
            label="preshape run builtin:dda (compiles the plant's kernels)")
    notices = [ln for ln in r.stderr.splitlines() if NOTICE in ln]
    check(len(notices) == 1, f"cold run: expected one notice line on stderr, got:\n{r.stderr}")
    run([exe, "learn", "builtin:dda", "--out", "params.json", "--budget", "3", "--quiet"], cwd=work,
        env=env, label="preshape learn builtin:dda --budget 3")
    for f in ("plan.csv", "ref.csv", "run.csv", "run.metrics.json", "params.json"):
        check((work / f).is_file(), f"{f} was not written")
    mine = work / "mine" / "dda.toml"
    mine.parent.mkdir()
    mine.write_text(run([exe, "list", "dda"], cwd=work, env=env, label="preshape list dda").stdout)
    run([exe, "plan", mine, "--out", "mine.csv"], cwd=tmp, env=env, label="preshape plan (a copied scenario)")
    check((work / "plan.csv").read_text() == (tmp / "mine.csv").read_text(),
          "the copied scenario plans differently")

    run([py, "-m", "pip", "install", "--quiet", f"{wheel}[plot]"], cwd=tmp, env=env,
        label="pip install the plot extra")
    run([exe, "demo", "--quick", "--out", "demo"], cwd=work, env=env, label="preshape demo --quick")
    run([py, ROOT / "tools" / "check_demo.py", work / "demo"], cwd=work, env=env,
        label="tools/check_demo.py")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--python", default=sys.executable, help="interpreter of the fresh venv")
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder (printed)")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="preshape-wheel-check-")).resolve()
    t0 = time.perf_counter()
    print(f"wheel check in {tmp}", flush=True)
    try:
        check(not tmp.is_relative_to(ROOT), f"{tmp} is inside the checkout")
        wheel_check(tmp, args.python)
    except Failed as exc:
        print(f"wheel check FAILED: {exc}", file=sys.stderr)
        return 1
    finally:
        if not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)
    print(f"wheel check passed in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
