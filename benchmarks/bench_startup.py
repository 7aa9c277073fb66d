"""Benchmark: the first ``preshape plan`` of the DDA after install, cold and warm.

Each measurement is a fresh process, ``python -m preshape plan builtin:dda --out ...``,
as a user types it after ``pip install preshape``:

* cold: numba's kernel cache empty (``NUMBA_CACHE_DIR`` pointed at a new temporary
  folder). The install compiled the plan's 16 kernels ahead of time (``preshape._ahead``,
  ``ahead_status`` says whether the interpreter uses them): nothing should compile. The one
  line the CLI prints when it compiles (``preshape.warmup.compile_notice``) is checked and
  reported;
* the six-joint arm's first plan (``cold_plan_ur5e_s``: ``builtin:ur5e_line``, a tool line
  with rigid-body dynamics, IK and the smooth solver, its own empty cache; needs the
  ``pinocchio`` extra for the model, else null);
* the anchor, side by side: the same cold and warm plans with the compiled-ahead kernels
  turned off (``PRESHAPE_AHEAD=0``, another empty cache: numba compiles the kernels on first
  use, as before they were compiled at install), ``cold_plan_jit_s`` and ``warm_plan_jit_s``;
* warm: the same command again with that cache filled (the best and the median of
  ``--repeat`` runs; the machine is shared, the best is the least disturbed);
* warm with bytecode (``warm_plan_bytecode_s``): the same, with Python's bytecode of every
  module compiled once (into a temporary ``PYTHONPYCACHEPREFIX``), as an installed wheel
  has it. The warm figure above is taken in the caller's environment: where that sets
  ``PYTHONDONTWRITEBYTECODE`` and the checkout has no ``__pycache__`` of its modules
  (``bytecode_written`` false), every process compiles preshape's 53 modules from source
  first (0.1-0.2 s).

Also measured, each in fresh processes: the interpreter alone (``python -c pass``), the
CLI's imports (``import preshape.cli, preshape.scenario``), numba's own floor
(``numba_floor_s``: import numpy and numba and call one trivial cached kernel, warm; the
first call loads numba's typing and lowering registries, and one of them,
``numba.np.arraymath``, imports ``scipy.linalg`` at its import to see whether BLAS is there,
whatever the kernels use: numba 0.68 with scipy 1.17, about 0.2 s for the registries and
0.2 s for scipy.linalg; no warm plan can be faster), and the CPU time (user + system) of
the cold and warm plans, which other processes on the machine disturb less than the wall
time. ``compile_s`` is cold minus warm CPU time: what numba's compilation costs.

Goals (issue 12): cold <= 10 s, warm <= 1.0 s.

Last output line: one JSON object with ``cold_plan_s`` and ``warm_plan_s`` (wall, s) and
the figures above.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GOAL_COLD_S = 10.0
GOAL_WARM_S = 1.0
SCENARIO = "builtin:dda"
FLOOR = """
import numpy as np
from numba import njit


@njit(cache=True)
def total(a):
    return a.sum()


total(np.ones(3))
"""


def timed(argv: list[str], env: dict[str, str]) -> tuple[float, float, subprocess.CompletedProcess]:
    """Run ``argv`` in a fresh process; (wall s, CPU s of the child, the result)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run(argv, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({r.returncode}):\n{r.stderr}")
    return wall, cpu, r


def best_of(n: int, argv: list[str], env: dict[str, str]) -> tuple[float, float, float]:
    """(best wall, median wall, best CPU) of ``n`` fresh runs."""
    walls, cpus = [], []
    for _ in range(n):
        w, c, _ = timed(argv, env)
        walls.append(w)
        cpus.append(c)
    return min(walls), statistics.median(walls), min(cpus)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--python", default=sys.executable, help="interpreter with preshape installed")
    ap.add_argument("--repeat", type=int, default=5, help="warm runs (best and median reported)")
    args = ap.parse_args()
    py = args.python
    with tempfile.TemporaryDirectory(prefix="preshape-bench-startup-") as tmp:
        cache = Path(tmp) / "numba-cache"
        cache.mkdir()
        env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
        plan = [py, "-m", "preshape", "plan", SCENARIO, "--out", str(Path(tmp) / "plan.csv")]

        python_s, _, _ = best_of(args.repeat, [py, "-c", "pass"], env)
        floor = Path(tmp) / "numba_floor.py"
        floor.write_text(FLOOR)
        timed([py, str(floor)], env)                     # compiles and caches it
        floor_s, _, floor_cpu = best_of(args.repeat, [py, str(floor)], env)
        import_s, import_med, _ = best_of(args.repeat, [py, "-c", "import preshape.cli, preshape.scenario"],
                                          env)
        probe = ("import preshape.timeopt._segments, preshape._ahead as a; "
                 "print(a.status()[0])")
        ahead_status = timed([py, "-c", probe], env)[2].stdout.strip()
        cold_s, cold_cpu, r = timed(plan, env)
        notices = [ln for ln in r.stderr.splitlines() if "compiling numerical kernels" in ln]
        warm_s, warm_med, warm_cpu = best_of(args.repeat, plan, env)
        _, _, again = timed(plan, env)
        n_cached = sum(1 for _ in cache.rglob("*.nbi"))
        env_pyc = {k: v for k, v in env.items() if k != "PYTHONDONTWRITEBYTECODE"}
        env_pyc["PYTHONPYCACHEPREFIX"] = str(Path(tmp) / "pycache")
        timed(plan, env_pyc)                             # writes the bytecode
        pyc_s, pyc_med, pyc_cpu = best_of(args.repeat, plan, env_pyc)
        ur_cache = Path(tmp) / "numba-cache-ur5e"
        ur_cache.mkdir()
        has_pin = timed([py, "-c", "import importlib.util as u; print(u.find_spec('pinocchio') is not None)"],
                        env)[2].stdout.strip() == "True"
        ur_s = None
        if has_pin:
            ur_s, _, r_ur = timed([py, "-m", "preshape", "plan", "builtin:ur5e_line", "--out",
                                   str(Path(tmp) / "ur5e.csv")], dict(env, NUMBA_CACHE_DIR=str(ur_cache)))
            ur_notices = sum("compiling numerical kernels" in ln for ln in r_ur.stderr.splitlines())
        jit_cache = Path(tmp) / "numba-cache-jit"
        jit_cache.mkdir()
        env_jit = dict(env, NUMBA_CACHE_DIR=str(jit_cache), PRESHAPE_AHEAD="0")
        jit_cold_s, jit_cold_cpu, _ = timed(plan, env_jit)
        jit_warm_s, _, _ = best_of(args.repeat, plan, env_jit)

    out = {
        "scenario": SCENARIO,
        "python": sys.version.split()[0] if py == sys.executable else py,
        "ahead_status": ahead_status,
        "cold_plan_s": round(cold_s, 3),
        "warm_plan_s": round(warm_s, 3),
        "warm_plan_median_s": round(warm_med, 3),
        "cold_plan_cpu_s": round(cold_cpu, 3),
        "warm_plan_cpu_s": round(warm_cpu, 3),
        "compile_s": round(cold_cpu - warm_cpu, 3),
        "warm_plan_bytecode_s": round(pyc_s, 3),
        "warm_plan_bytecode_median_s": round(pyc_med, 3),
        "warm_plan_bytecode_cpu_s": round(pyc_cpu, 3),
        "bytecode_written": not env.get("PYTHONDONTWRITEBYTECODE"),
        "python_startup_s": round(python_s, 3),
        "import_s": round(import_s, 3),
        "import_median_s": round(import_med, 3),
        "numba_floor_s": round(floor_s, 3),
        "numba_floor_cpu_s": round(floor_cpu, 3),
        "kernels_cached": n_cached,
        "cold_notice_lines": len(notices),
        "cold_notice": notices[0] if notices else None,
        "warm_notice_lines": sum("compiling numerical kernels" in ln for ln in again.stderr.splitlines()),
        "cold_plan_ur5e_s": None if ur_s is None else round(ur_s, 3),
        "cold_plan_ur5e_notice_lines": None if ur_s is None else ur_notices,
        "cold_plan_jit_s": round(jit_cold_s, 3),
        "cold_plan_jit_cpu_s": round(jit_cold_cpu, 3),
        "warm_plan_jit_s": round(jit_warm_s, 3),
        "cold_speedup_vs_jit": round(jit_cold_s / cold_s, 2),
        "goal_cold_s": GOAL_COLD_S,
        "goal_warm_s": GOAL_WARM_S,
        "cold_goal_met": cold_s <= GOAL_COLD_S,
        "warm_goal_met": warm_s <= GOAL_WARM_S,
        "warm_bytecode_goal_met": pyc_s <= GOAL_WARM_S,
    }
    print(f"cold plan {cold_s:.2f} s (CPU {cold_cpu:.2f} s; goal {GOAL_COLD_S:g} s), warm plan best "
          f"{warm_s:.2f} s, median {warm_med:.2f} s (CPU {warm_cpu:.2f} s; goal {GOAL_WARM_S:g} s); "
          f"python {python_s:.2f} s, imports {import_s:.2f} s, numba floor {floor_s:.2f} s "
          f"(CPU {floor_cpu:.2f} s); {n_cached} kernels cached")
    print(f"warm plan with bytecode best {pyc_s:.2f} s, median {pyc_med:.2f} s (CPU {pyc_cpu:.2f} s)")
    print(f"cold stderr notice: {notices[0] if notices else '(none)'}")
    print(f"compiled-ahead kernels: {ahead_status}; anchor without them (numba compiles on first use): "
          f"cold {jit_cold_s:.2f} s (CPU {jit_cold_cpu:.2f} s), warm {jit_warm_s:.2f} s")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
