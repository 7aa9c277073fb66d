"""numba's ``njit``, imported only when a kernel is first needed.

Importing numba takes about 0.4 s, more than a whole plan of a planar arm once its kernels
are compiled ahead of time (:mod:`preshape._ahead`). So preshape's kernel modules decorate
with :func:`njit` from here: it records the function and the options, and numba is imported,
and every recorded kernel made a real numba dispatcher, the first time one of them is called
(or an attribute of one read) from Python. At that moment each module global bound to a
recorded kernel is rebound to its dispatcher, so numba, when it compiles a kernel that calls
another, finds a dispatcher where it looks for one. The kernels, their compilation and their
cache are numba's own: only the moment numba is imported moves.

Code run after numba's import can be registered with :func:`when_numba` (the CLI's
"compiling" notice listens to numba's compile events from then on).

The hand-over holds a lock: threads that first call kernels at the same moment wait for it
(without it, a second thread could find numba loaded but its kernel not made yet).
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable
from typing import Any

_PENDING: list[_Kernel] = []
_HOOKS: list[Callable[[], None]] = []
_READY = False
_LOCK = threading.RLock()   # re-entrant: numba's typing of a kernel can ask for another


class _Kernel:
    """A function to be compiled by numba with ``options``; a numba dispatcher once needed."""

    def __init__(self, func: Callable[..., Any], options: dict[str, Any]) -> None:
        self.py_func = func
        self.options = options
        self.real: Any = None
        self.__name__ = func.__name__
        self.__qualname__ = func.__qualname__
        self.__module__ = func.__module__
        self.__doc__ = func.__doc__
        self.__wrapped__ = func

    def __call__(self, *args: Any) -> Any:
        real = self.real
        if real is None:
            real = materialize(self)
        return real(*args)

    def __getattr__(self, name: str) -> Any:
        return getattr(materialize(self), name)

    def __repr__(self) -> str:
        return f"<preshape kernel {self.__module__}.{self.__qualname__} (numba not loaded yet)>"


def njit(func: Callable[..., Any] | None = None, **options: Any) -> Any:
    """Like :func:`numba.njit` (``@njit``, ``@njit(cache=True, ...)``), numba loaded on first use.

    Parameters
    ----------
    func : callable, optional
        The function (``@njit`` without parentheses).
    **options
        numba's ``njit`` options.

    Returns
    -------
    object
        The kernel (a numba dispatcher once numba is loaded), or a decorator making one.
    """
    if _READY:
        import numba

        return numba.njit(func, **options) if func is not None else numba.njit(**options)

    def make(f: Callable[..., Any]) -> Any:
        with _LOCK:
            if _READY:
                import numba

                return numba.njit(**options)(f)
            kernel = _Kernel(f, options)
            _PENDING.append(kernel)
            return kernel

    return make(func) if func is not None else make


def materialize(kernel: _Kernel) -> Any:
    """Load numba, make every recorded kernel a dispatcher, rebind the module globals.

    Parameters
    ----------
    kernel : _Kernel
        The kernel asked for.

    Returns
    -------
    numba dispatcher
        ``kernel``'s dispatcher.
    """
    if kernel.real is not None:
        return kernel.real
    with _LOCK:
        if kernel.real is not None:          # made by another thread meanwhile
            return kernel.real
        _hand_over()
    return kernel.real


def _hand_over() -> None:
    """:func:`materialize`'s work, under its lock: every pending kernel made a dispatcher,
    the module globals rebound, the hooks run."""
    global _READY
    import numba
    from numba.extending import typeof_impl

    if not _READY:
        @typeof_impl.register(_Kernel)
        def _typeof_kernel(val, c):   # a kernel bound somewhere the rebinding did not reach
            return numba.typeof(materialize(val), c.purpose)

    _READY = True
    pending, _PENDING[:] = list(_PENDING), []
    for k in pending:
        if k.real is None:
            k.real = numba.njit(**k.options)(k.py_func)
    swap = {id(k): k.real for k in pending}
    for name, mod in list(sys.modules.items()):
        if name.split(".")[0] != "preshape" or mod is None:
            continue
        space = vars(mod)
        for key, value in list(space.items()):
            if type(value) is _Kernel and id(value) in swap:
                space[key] = swap[id(value)]
    hooks, _HOOKS[:] = list(_HOOKS), []
    for hook in hooks:
        hook()


def numba_loaded() -> bool:
    """Whether preshape's kernels have been handed to numba (numba imported)."""
    return _READY


def when_numba(hook: Callable[[], None]) -> Callable[[], None]:
    """Run ``hook`` right after numba is loaded for the kernels (now, if it already is).

    Parameters
    ----------
    hook : callable
        No arguments.

    Returns
    -------
    callable
        Cancels ``hook`` if it has not run yet.
    """
    with _LOCK:
        now = _READY
        if not now:
            _HOOKS.append(hook)
    if now:
        hook()
        return lambda: None

    def cancel() -> None:
        if hook in _HOOKS:
            _HOOKS.remove(hook)

    return cancel
