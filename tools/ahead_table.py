"""Print :data:`preshape._ahead.KERNELS`: the kernels a plan calls from Python, with their types.

    .venv/bin/python tools/ahead_table.py [SCENARIO ...]

Runs ``preshape plan`` of each scenario (default: the shipped scenarios that plan without a
robot program: ``builtin:dda``, ``two_link_line``, ``ur5e_line``, ``pinocchio_serial3``,
``mujoco_two_link``, ``ur5e_arc``; the extras ``pinocchio`` and ``mujoco`` load their models, the
kernels need neither) in this process with an empty numba cache and the compiled-ahead
extension turned off, records which kernels numba compiles for calls from Python (not the
ones it compiles for other kernels) and their full signatures, and prints the table to
paste into ``src/preshape/_ahead.py``. Takes about 2 minutes (it compiles them).
"""

from __future__ import annotations

import os
import sys
import tempfile

os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="ahead-table-")
os.environ["PRESHAPE_AHEAD"] = "0"


def render(t) -> str:
    """A numba type in the notation numba's signature strings use."""
    from numba.core import types

    if isinstance(t, types.Array):
        if not t.mutable:
            if t.layout != "C":
                raise SystemExit(f"read-only array argument {t}: only C layout ahead of time")
            return f"Array({render(t.dtype)}, {t.ndim}, 'C', readonly=True)"
        dims = [":"] * t.ndim
        if t.layout == "C":
            dims[-1] = "::1"
        elif t.layout == "F":
            dims[0] = "::1"
        return f"{render(t.dtype)}[{', '.join(dims)}]"
    if isinstance(t, types.Boolean):
        return "boolean"
    if isinstance(t, types.UniTuple):
        return f"UniTuple({render(t.dtype)}, {t.count})"
    if isinstance(t, types.BaseTuple):
        return "Tuple((" + ", ".join(render(x) for x in t.types) + ("," if len(t) == 1 else "") + "))"
    if isinstance(t, (types.Integer, types.Float)):
        return str(t)
    if isinstance(t, types.NoneType):
        return "none"
    raise SystemExit(f"argument type {t!r} has no notation here")


def _pieces(ret: str, args: list[str], width: int = 96) -> list[str]:
    """``ret(args)`` cut between arguments into pieces of at most about ``width`` characters."""
    out, cur = [], ret + "("
    for k, arg in enumerate(args):
        part = arg + (", " if k < len(args) - 1 else ")")
        if len(cur) + len(part) > width and cur.strip():
            out.append(cur)
            cur = part
        else:
            cur += part
    return out + [cur]


def main(scenarios: list[str]) -> int:
    from numba.core import event

    from preshape.cli import main as cli

    depth = [0]
    top: dict[int, object] = {}

    class Listener(event.Listener):
        def on_start(self, ev):
            if depth[0] == 0:
                d = ev.data["dispatcher"]
                if getattr(d.py_func, "__module__", "").startswith("preshape."):
                    top[id(d)] = d
            depth[0] += 1

        def on_end(self, ev):
            depth[0] -= 1

    with event.install_listener("numba:compile", Listener()):
        for name in scenarios:
            out = tempfile.mktemp(suffix=".csv")
            if cli(["plan", name, "--out", out]) != 0:
                return 1
    rows = []
    for d in top.values():
        for sig in d.signatures:
            full = d.overloads[sig].signature
            rows.append((d.py_func.__module__, d.py_func.__name__, render(full.return_type),
                         [render(a) for a in full.args]))
    rows.sort()
    print("KERNELS: tuple[tuple[str, str, str], ...] = (")
    for mod, fn, ret, args in rows:
        print(f'    ("{mod}", "{fn}",')
        print("\n".join(f'     "{piece}"' for piece in _pieces(ret, args)) + "),")
    print(")")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:] or ["builtin:dda", "builtin:two_link_line", "builtin:ur5e_line",
                          "builtin:pinocchio_serial3", "builtin:mujoco_two_link", "builtin:ur5e_arc"]))
