"""Preshaping: the reference ``y = x_d + z`` that makes a known controller track ``x_d``.

* :mod:`~preshape.preshaping.shape`: :func:`preshape` (conventions in its module docstring),
  :func:`rest_torque` (the torque that holds the robot after the end);
* :mod:`preshape.preshaping._inverse`: the inverse of every controller model;
* :mod:`preshape.preshaping._grid`: the nominal torques on the controller grid;
* :mod:`~preshape.preshaping.reference`: :class:`Reference` and its safety report;
* :mod:`~preshape.preshaping.transfer`: the error transfer of a misestimated controller
  (Shiller & Chang 1995, sec. 3.1), stability regions and their plots.
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_namespace

# each name loads its module on first use
__getattr__, __dir__ = lazy_namespace(__name__, {
    "_inverse": ("STABILITY_MARGIN", "TAIL_MAX", "TAIL_TIME_CONSTANTS", "hold_discretization"),
    "_safety": ("UNSETTLED",), "reference": ("Reference",),
    "shape": ("HOLDS", "ends_at_rest", "preshape", "rest_torque"),
})

if TYPE_CHECKING:
    from ._inverse import STABILITY_MARGIN, TAIL_MAX, TAIL_TIME_CONSTANTS, hold_discretization
    from ._safety import UNSETTLED
    from .reference import Reference
    from .shape import HOLDS, ends_at_rest, preshape, rest_torque

__all__ = ["HOLDS", "Reference", "STABILITY_MARGIN", "TAIL_MAX", "TAIL_TIME_CONSTANTS",
           "UNSETTLED", "ends_at_rest", "hold_discretization", "preshape", "rest_torque"]
