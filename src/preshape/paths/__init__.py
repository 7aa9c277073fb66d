"""Paths: workspace curves and their joint-space images, parameterized by ``s``.

A :class:`JointPath` (:mod:`~preshape.paths.base`) is what the time-optimal solver
consumes: ``q(s)``, ``q'(s)`` and ``q''(s)`` for ``s`` in ``[0, length]``, each of shape
``(n_samples, n_joints)``.

* :mod:`~preshape.paths.curves`: planar tool-point curves by arc length with exact
  derivatives (:class:`Line`, :class:`Arc`, :class:`Polyline` with tangent blends,
  :class:`Spline`) and the arc-length table;
* :mod:`~preshape.paths.planar`: :class:`CartesianPath`, a curve followed by the tool point
  of a planar two-joint arm (analytic inverse kinematics);
* :mod:`~preshape.paths.joint`: :class:`JointSpline`, a C2 spline through joint waypoints;
* :mod:`~preshape.paths.tool`: :class:`ToolPath`, a 3-D tool path with an orientation
  (:mod:`~preshape.paths.orientation`) followed by a six- or seven-joint arm (inverse
  kinematics by continuation; exact ``q'``, ``q''`` from the Jacobian).

The paper's paths are in :mod:`preshape.presets`.
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_namespace

# each name loads its module on first use: a planar path does not load the 3-D tool paths
__getattr__, __dir__ = lazy_namespace(__name__, {
    "base": ("JointPath",), "curves": ("Arc", "Curve", "Line", "Polyline", "Spline", "ThreePointArc"),
    "joint": ("JointSpline",), "orientation": ("FixedOrientation", "Orientation", "SlerpOrientation"),
    "planar": ("CHECK_SPACING", "SINGULAR_TOL", "CartesianPath"), "tool": ("ToolPath",),
})

if TYPE_CHECKING:
    from .base import JointPath
    from .curves import Arc, Curve, Line, Polyline, Spline, ThreePointArc
    from .joint import JointSpline
    from .orientation import FixedOrientation, Orientation, SlerpOrientation
    from .planar import CHECK_SPACING, SINGULAR_TOL, CartesianPath
    from .tool import ToolPath

__all__ = ["Arc", "CHECK_SPACING", "CartesianPath", "Curve", "FixedOrientation", "JointPath",
           "JointSpline", "Line", "Orientation", "Polyline", "SINGULAR_TOL", "SlerpOrientation",
           "Spline", "ThreePointArc", "ToolPath"]
