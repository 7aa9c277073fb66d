"""All exceptions and warnings raised by preshape.

Every exception subclasses a built-in (mostly :class:`ValueError`), so ``except
ValueError`` keeps working. Messages name the quantity, the joint (1-based, as in the
paper's tables), the value and the limit, for example::

    torque of joint 2 at s = 0.412 m is 12.3 N·m, beyond its limit 10 N·m
"""

from __future__ import annotations


class PreshapeError(Exception):
    """Base class of every preshape error."""


class InputError(PreshapeError, ValueError):
    """Bad input: a field, file, array or option has the wrong shape, type or value."""


class ScenarioError(InputError):
    """A scenario file is malformed; the message names the field."""


class TrajectoryFileError(InputError):
    """A trajectory or run file (CSV/JSON) is malformed; the message names row and column."""


class PathError(PreshapeError, ValueError):
    """A path cannot be followed: unreachable point or kinematic singularity."""


class InfeasibleError(PreshapeError, ValueError):
    """No motion along the path satisfies the limits (e.g. gravity above a torque limit)."""


class ControllerError(PreshapeError, ValueError):
    """A controller cannot be inverted (improper or non-minimum-phase inverse)."""


class LimitError(PreshapeError, ValueError):
    """A preshaped reference leaves a joint or controller limit (and no opt-in was given).

    Parameters
    ----------
    what : str
        The violation (joint, time, value, limit), without the way to accept it.
    opt_in : str
        How to accept it here (the API keyword; the command line names its flag).
    """

    def __init__(self, what: str, opt_in: str = "allow_out_of_limits=True") -> None:
        super().__init__(f"{what}; pass {opt_in} to accept")
        self.what = what

    def with_opt_in(self, opt_in: str) -> LimitError:
        """The same error, naming another way to accept it.

        Parameters
        ----------
        opt_in : str
            E.g. the command line's flag, ``"--allow-out-of-limits"``.
        """
        return LimitError(self.what, opt_in)


class SolverError(PreshapeError, RuntimeError):
    """A solver's result failed its own independent check and no finer grid within the
    caps passed it: no plan is returned rather than one that leaves a limit."""


class PlantError(PreshapeError, RuntimeError):
    """A plant run failed: a command failed, timed out, or wrote garbage."""


class Terminated(BaseException):
    """SIGTERM or SIGHUP while a :func:`preshape.plants.command.termination_signals` block
    runs, raised in the main thread like :class:`KeyboardInterrupt` for SIGINT.

    It unwinds through ``finally`` blocks, so a plant stops its robot program (and waits for
    it) before the process exits, and a learning log keeps every completed trial. Not an
    :class:`Exception`: ``except Exception`` does not swallow it.

    Parameters
    ----------
    signum : int
        The signal number.

    Attributes
    ----------
    signum : int
        The signal number (exit status ``128 + signum`` by convention).
    name : str
        Its name, e.g. ``"SIGTERM"``.
    """

    def __init__(self, signum: int) -> None:
        import signal

        super().__init__(signum)
        self.signum = signum
        self.name = signal.Signals(signum).name


class SaturationWarning(UserWarning):
    """A plant clipped a command or saturated an actuator (joint, time and amount named)."""


class PreshapeWarning(UserWarning):
    """Any other warning a user should see (e.g. learning fell back to no preshaping)."""


def joint_name(j: int) -> str:
    """Human-readable, 1-based joint name used in every message (``joint 1`` for index 0).

    Parameters
    ----------
    j : int
        0-based joint index.

    Returns
    -------
    str
        ``"joint {j + 1}"``.
    """
    return f"joint {j + 1}"
