"""The kernels compiled ahead of time (preshape._ahead): used, exact, checked, never stale."""

from __future__ import annotations

import importlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import preshape
from preshape import _ahead, presets, timeopt
from preshape.cli import main as cli
from preshape.paths import JointSpline
from preshape.timeopt import _grid, _segments
from preshape.timeopt.constraints import JointAccelerationLimit, ToolSpeedLimit

PACKAGE = Path(preshape.__file__).resolve().parent


def _status_in(package_parent: Path, env_extra: dict[str, str] | None = None) -> str:
    """``preshape._ahead.status()[0]`` in a fresh interpreter importing preshape from there."""
    env = {k: v for k, v in os.environ.items() if k != "PRESHAPE_AHEAD"}
    env.update(env_extra or {})
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import preshape.timeopt._segments; "
            "import preshape._ahead as a; assert a.__file__.startswith(sys.argv[1]); print(a.status()[0])")
    out = subprocess.run([sys.executable, "-c", code, str(package_parent)], env=env, capture_output=True,
                         text=True, timeout=120, check=True)
    return out.stdout.strip()


def test_the_install_built_and_uses_them():
    # the project's own install (make install, pip install of the wheel) builds the extension
    state, detail = _ahead.status()
    assert state == "loaded", f"{state}: {detail} (rebuild: pip install --no-deps -e ., or make test)"


def test_table_is_what_a_plan_calls(tmp_path):
    """Every listed kernel is called by a plan of the shipped planar and six-joint scenarios with
    exactly its listed types (tools/ahead_table.py rewrites the table when this fails)."""
    pytest.importorskip("pinocchio")   # the models of the six-joint arms (their kernels need neither)
    pytest.importorskip("mujoco")
    listed = {_ahead.symbol(m, f) for m, f, _ in _ahead.KERNELS}
    seen: set[str] = set()
    for name in ("builtin:dda", "builtin:two_link_line", "builtin:ur5e_line", "builtin:pinocchio_serial3",
                 "builtin:mujoco_two_link", "builtin:ur5e_arc"):
        with _ahead.traced() as calls:
            assert cli(["plan", name, "--out", str(tmp_path / "plan.csv")]) == 0
        called = {sym for sym, _ in calls}
        seen |= called
        wrappers = {_ahead.symbol(m, f): getattr(importlib.import_module(m), f) for m, f, _ in _ahead.KERNELS}
        wrappers["timeopt___margins___chords"] = importlib.import_module(
            "preshape.timeopt._margins")._chords_ahead
        off = [sym for sym, args in calls if not wrappers[sym].matches(args)]
        assert off == [], f"{name}: calls with other types than compiled ahead: {sorted(set(off))}"
    assert seen == listed, listed ^ seen


@pytest.mark.parametrize("scenario", ["builtin:dda", "builtin:ur5e_line"])
def test_a_first_plan_compiles_nothing(tmp_path, scenario):
    """With an empty kernel cache, planning the DDA (or the UR5e's tool line: rigid-body
    dynamics, tool-path IK, smooth solver) prints no compile notice and compiles nothing."""
    if scenario == "builtin:ur5e_line":
        pytest.importorskip("pinocchio")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    env.pop("PRESHAPE_AHEAD", None)
    out = subprocess.run([sys.executable, "-m", "preshape", "plan", scenario, "--out",
                          str(tmp_path / "p.csv")], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "compiling" not in out.stderr, out.stderr
    assert not list((tmp_path / "cache").rglob("*.nbi")), "numba compiled something"


def test_six_joint_plan_same_numbers_as_numba(tmp_path):
    """The UR5e's tool line planned with the compiled-ahead kernels and with numba's: the same file."""
    pytest.importorskip("pinocchio")
    assert cli(["plan", "builtin:ur5e_line", "--out", str(tmp_path / "ahead.csv")]) == 0
    with _ahead.disabled():
        assert cli(["plan", "builtin:ur5e_line", "--out", str(tmp_path / "numba.csv")]) == 0
    assert (tmp_path / "ahead.csv").read_bytes() == (tmp_path / "numba.csv").read_bytes()


def test_a_plan_does_not_load_numba(tmp_path):
    """preshape._jit: with the kernels compiled ahead, a planar plan never imports numba (0.4 s)."""
    code = ("import sys; from preshape.cli import main; rc = main(['plan', 'builtin:dda', '--out', "
            "sys.argv[1]]); print('numba' in sys.modules, rc)")
    env = {k: v for k, v in os.environ.items() if k != "PRESHAPE_AHEAD"}
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path / "p.csv")], env=env,
                         capture_output=True, text=True, timeout=300)
    assert out.stdout.split()[-2:] == ["False", "0"], out.stdout + out.stderr


def test_lazy_kernels_become_numba_dispatchers():
    """Once numba is needed, each recorded kernel is a dispatcher under its module's name, so a
    kernel calling another compiles (here: margin_kernel calling _chords, through the wrapper)."""
    from numba.core.registry import CPUDispatcher

    from preshape import _jit
    from preshape.timeopt import _margins

    x = np.linspace(0.0, 1.0, 6)
    A = np.outer(x, [1.0, 2.0]) ** 2
    h = np.diff(x)
    est = _margins._chords(A, h)   # numba's (the module global, called from Python)
    assert _jit.numba_loaded()
    assert isinstance(_margins._chords, CPUDispatcher)
    assert isinstance(_margins.margin_kernel.jit.real, CPUDispatcher)
    np.testing.assert_array_equal(est, _margins._chords_ahead(A, h))


def _problems():
    two = presets.two_link_arm(gravity=True)
    spline = JointSpline([[0.0, 0.0], [0.8, -0.6], [1.5, 0.4], [2.0, 1.2]])
    dda = presets.dda(friction=True)
    adept = presets.adept_one()
    return [
        ("dda friction", lambda: timeopt.solve(dda, presets.dda_path(dda), n_grid=1000)),
        ("dda uniform", lambda: timeopt.solve(dda, presets.dda_path(dda), n_grid=300, grid="uniform")),
        ("two-link limits", lambda: timeopt.solve(
            two, spline, n_grid=200, qd_max=[2.0, 2.5],
            constraints=[JointAccelerationLimit([20.0, 30.0]), ToolSpeedLimit(1.5)])),
        ("two-link moving ends", lambda: timeopt.solve(two, spline, n_grid=100, sd_start=0.3, sd_end=0.2)),
        ("adept", lambda: timeopt.solve(adept, presets.adept_path(adept), n_grid=400)),
        ("two-link smooth", lambda: timeopt.solve(two, spline, n_grid=150, torque_rate=[400.0, 400.0])),
    ]


@pytest.mark.parametrize("case", range(6), ids=[n for n, _ in _problems()])
def test_same_numbers_as_numba(case):
    """Bit for bit: the plan and its samples with the compiled-ahead kernels and with numba's."""
    _, make = _problems()[case]
    ours = make()
    with _ahead.disabled():
        ref = make()
    for field in ("s", "sd", "sdd", "t"):
        assert np.array_equal(getattr(ours, field), getattr(ref, field)), field
    assert ours.duration == ref.duration
    a, b = ours.trajectory(1e-3), ref.trajectory(1e-3)
    for field in ("t", "q", "qd", "qdd", "tau"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field


def test_other_types_go_to_numba():
    """The extension's own wrappers would misread these (an int array as floats, a strided one
    as contiguous): they go to numba, with its numbers."""
    x = np.linspace(1.0, 2.0, 11)
    u = np.zeros(10)
    h = np.full(10, 0.1)
    f = _segments.segment_times
    assert f.matches((x, u, u, h))
    for args in [(x[::2], u[::2], u[::2], h[::2]), (np.arange(11), u, u, h),
                 (x.astype(np.float32), u, u, h)]:
        assert not f.matches(args)
        np.testing.assert_array_equal(f(*args), f.jit(*args))
    assert not f.matches((np.ones((11, 1)), u, u, h))
    assert not f.matches((x, u, u))
    ro = x.copy()
    ro.flags.writeable = False
    assert not f.matches((ro, u, u, h))
    assert not _segments.sample_kernel.matches((np.zeros(3, dtype=np.int32),) + (x,) * 6)
    assert not _grid._drift_kernel.matches((x, x, np.ones((11, 2)), np.ones((11, 2)), np.ones((11, 2)),
                                             np.ones((11, 2)), 3))   # an int where a float array goes


def test_numpy_error_model_kept():
    """_drift_kernel divides by zero on a path that never moves: nan, as numba gives, not an error."""
    s = np.linspace(0.0, 1.0, 5)
    ones = np.ones((5, 2))
    args = (s, np.zeros(5), ones, ones, ones, ones, np.ones(2))
    assert _grid._drift_kernel.matches(args)
    out = _grid._drift_kernel(*args)
    np.testing.assert_array_equal(out, _grid._drift_kernel.jit(*args))
    assert np.isnan(out).all()


def test_stale_and_off(tmp_path):
    """A copy of the package is "loaded"; once a kernel's source is edited it is "stale" (numba is
    used); PRESHAPE_AHEAD=0 turns it "off"."""
    copy = tmp_path / "site" / "preshape"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    assert _status_in(copy.parent) == "loaded"
    assert _status_in(copy.parent, {"PRESHAPE_AHEAD": "0"}) == "off"
    seg = copy / "timeopt" / "_segments.py"
    seg.write_text(seg.read_text(encoding="utf-8") + "\n# edited\n", encoding="utf-8")
    assert _status_in(copy.parent) == "stale"
    for so in copy.glob("_kernels_ahead*.json"):
        so.unlink()
    assert _status_in(copy.parent) == "stale"
    for so in copy.glob("_kernels_ahead*"):
        so.unlink()
    assert _status_in(copy.parent) == "missing"


def test_matcher_reads_every_notation_of_the_table():
    """Read-only arrays, None and scalars, as tools/ahead_table.py writes them."""
    m = _ahead._matcher("float64[::1](Array(int64, 1, 'C', readonly=True), none, float64[:, ::1], "
                        "boolean, int64, float64)")
    ro = np.arange(3)
    ro.flags.writeable = False
    good = (ro, None, np.zeros((2, 2)), True, 3, 1.5)
    assert m(good)
    for k, bad in [(0, np.arange(3)), (1, 0), (2, np.zeros((2, 2)).T), (3, 1), (4, 3.0), (5, 2),
                   (4, 2**63)]:
        args = list(good)
        args[k] = bad
        assert not m(tuple(args)), (k, bad)


def test_first_use_from_several_threads_at_once():
    """preshape._jit's hand-over to numba holds a lock: threads first calling different
    kernels at the same moment all get their results (without it a thread could find numba
    loaded but its kernel not made yet: "'NoneType' object is not callable")."""
    code = """
import threading
from preshape import _jit
ks = []
for i in range(300):
    ns = {}
    exec(f"def k{i}(x):\\n    return x + {i}\\n", ns)
    ks.append(_jit.njit(cache=False)(ns[f"k{i}"]))
bar = threading.Barrier(4)
out, errs = {}, []
def run(j):
    bar.wait()
    try:
        out[j] = ks[-1 - j](1.0)
    except Exception as e:
        errs.append(repr(e))
th = [threading.Thread(target=run, args=(j,)) for j in range(4)]
for t in th: t.start()
for t in th: t.join()
print(sorted(out.items()) == [(j, 300.0 - j) for j in range(4)], errs)
"""
    env = dict(os.environ, PRESHAPE_AHEAD="0")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=300)
    assert out.stdout.strip() == "True []", out.stdout + out.stderr
