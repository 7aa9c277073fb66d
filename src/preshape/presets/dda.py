"""The UCLA Direct Drive Arm of the paper's experiments (Shiller & Chang 1995, sec. 5.1-5.5).

The arm (:func:`dda`, a parallelogram five-bar :class:`~preshape.robots.planar.PlanarArm`),
its motor friction (eq. 35, :func:`dda_friction`) and its paths (:func:`dda_path`, like
Fig. 4, and a second one, :func:`dda_path_b`). Every number is documented, with its source
or assumption and the calibration of the mass scale, in ``docs/robots.md``. The
position-loop cascade of Table 1 is :meth:`preshape.controllers.DDACascade.paper`;
:func:`dda_plant` is the simulated arm under it, with the dynamics the planner does not know.
"""

from __future__ import annotations

import numpy as np

from ..controllers.linear import DDACascade
from ..paths.curves import Spline
from ..paths.planar import CartesianPath
from ..plants.simulated import SimulatedPlant, Unmodeled
from ..robots.base import Friction, JointLimits, Robot
from ..robots.planar import Link, ParallelogramLinks, PlanarArm

# ----------------------------------------------------------------- the DDA
#: Real actuator torque limit of the DDA's Yokogawa motors (paper §5.1), N·m.
DDA_TAU_REAL = 30.0
#: Torque limit used for planning the DDA's time-optimal motions (paper §5.2), N·m.
DDA_TAU_PLAN = 10.0
#: DDA encoder resolution after division by 10 (paper §5.1), counts per revolution.
DDA_COUNTS_PER_REV = 65536
#: Motor friction of the DDA (paper eq. 35): Coulomb, N·m, and viscous, N·m·s/rad.
DDA_COULOMB = 1.0
DDA_VISCOUS = 0.3986


#: DDA link lengths, m (tool point at l1 + l2 reach).
DDA_L1, DDA_L2, DDA_L3 = 0.5, 0.5, 0.1
#: Yokogawa DD-motor rotor inertia assumed for both DDA motors, kg·m².
DDA_ROTOR = 0.025
#: Calibrated DDA mass scale (docs/robots.md, benchmarks/calibrate_dda.py).
DDA_MASS_SCALE = 1.0777


def dda_links(mass_scale: float = DDA_MASS_SCALE) -> ParallelogramLinks:
    """The DDA's link data (see docs/robots.md); link masses multiplied by ``mass_scale``.

    Parameters
    ----------
    mass_scale : float, optional
        Multiplier of all link and payload masses (default the calibrated
        :data:`DDA_MASS_SCALE`).
    """
    k = float(mass_scale)
    return ParallelogramLinks(
        upper=Link.uniform_bar(DDA_L1, 3.0 * k),
        # uniform bar from l3 behind the elbow to the tool point: l = elbow-to-tool
        forearm=Link(DDA_L2, 2.4 * k, (DDA_L2 - DDA_L3) / 2, 2.4 * k * (DDA_L2 + DDA_L3) ** 2 / 12),
        crank=Link.uniform_bar(DDA_L3, 0.6 * k),
        coupler=Link.uniform_bar(DDA_L1, 1.2 * k),
        payload=1.0 * k,
        rotor=(DDA_ROTOR, DDA_ROTOR),
    )


def dda_friction() -> Friction:
    """The DDA's motor friction (paper eq. 35): Coulomb 1 N·m, viscous 0.3986 N·m·s/rad.

    Unmodeled in planning (the paper planned without it); used by the plants and by the
    PS/FRIC and OPT/FRIC examples.
    """
    return Friction.make(2, coulomb=DDA_COULOMB, viscous=DDA_VISCOUS)


def dda(friction: bool = False, *, tau_max: float = DDA_TAU_PLAN,
        mass_scale: float = DDA_MASS_SCALE) -> PlanarArm:
    """The UCLA Direct Drive Arm: a horizontal parallelogram arm, motors at the base.

    Parameters
    ----------
    friction : bool
        Include the motor friction of :func:`dda_friction` (default: frictionless, as
        planned in the paper).
    tau_max : float
        Symmetric torque limit of both joints, N·m (default the paper's planning limit
        10 N·m; the motors' real limit is :data:`DDA_TAU_REAL`).
    mass_scale : float
        Multiplier of all link masses (calibration knob; default the calibrated value).

    Returns
    -------
    PlanarArm
        ``coords="absolute"`` (q2 is the forearm's absolute angle), no gravity.
    """
    J1, J2, R = dda_links(mass_scale).lumped()
    return PlanarArm(
        DDA_L1, DDA_L2, J1, J2, R, coords="absolute",
        friction=dda_friction() if friction else None,
        limits=JointLimits.make(2, tau_max=tau_max),
        name="UCLA DDA")


# ------------------------------------------------------------------ paths
#: Points of :func:`dda_path` (m): an S across the DDA's workspace, 1.100 m long.
DDA_PATH_POINTS = ((0.214, -0.385), (0.548, -0.289), (0.500, 0.093), (0.739, 0.331))
#: Points of :func:`dda_path_b` (m): a second, mirrored S of the DDA for transfer tests.
DDA_PATH_B_POINTS = ((0.700, -0.350), (0.420, -0.150), (0.560, 0.200), (0.300, 0.450))


def dda_path(robot: Robot | None = None) -> CartesianPath:
    """The DDA's nominal path, like the paper's Fig. 4 (1.1 m).

    A :class:`Spline` through :data:`DDA_PATH_POINTS` (horizontal plane, base at the
    origin), elbow branch ``+1``. Its time-optimal motion at ±10 N·m takes about 1.17 s
    with a peak tip speed of about 1.8 m/s (docs/robots.md).

    Parameters
    ----------
    robot : Robot, optional
        Default :func:`dda` (frictionless).
    """
    return CartesianPath(robot or dda(), Spline(DDA_PATH_POINTS), elbow=1)


def dda_path_b(robot: Robot | None = None) -> CartesianPath:
    """A second DDA path (an S through :data:`DDA_PATH_B_POINTS`), for transfer of gains.

    Parameters
    ----------
    robot : Robot, optional
        Default :func:`dda` (frictionless).
    """
    return CartesianPath(robot or dda(), Spline(DDA_PATH_B_POINTS), elbow=1)


# ------------------------------------------------------------------ the plant
#: Unmodeled dynamics of the simulated DDA beyond those the paper names (friction,
#: encoder, saturation): the driver's current loop as a first-order lag (about 300 Hz)
#: and one sample of computation delay in the 1 kHz host loop (read the encoder,
#: compute, write the D/A). They are why learned gains beat the nominal ones (OPT < PS).
DDA_CURRENT_LAG = 5e-4
DDA_DELAY = 1


def dda_drive() -> dict:
    """The simulated DDA's drive as the inverse can model it (beyond the paper's cascade).

    Returns
    -------
    dict
        ``preshape()`` keywords: ``delay`` (:data:`DDA_DELAY` samples of the host loop) and
        ``current_lag`` (:data:`DDA_CURRENT_LAG` s, the driver's current loop).
    """
    return {"delay": DDA_DELAY, "current_lag": DDA_CURRENT_LAG}


def dda_plant(robot: PlanarArm | None = None) -> SimulatedPlant:
    """The simulated DDA: the cascade of Table 1 with dynamics the planner does not know.

    Parameters
    ----------
    robot : PlanarArm, optional
        The arm simulated as the true robot (default :func:`dda`, frictionless: the motor
        friction is part of the unmodeled dynamics).

    Returns
    -------
    SimulatedPlant
        With motor friction (eq. 35), a 16-bit encoder, ±30 N·m actuators, the current
        lag :data:`DDA_CURRENT_LAG` and :data:`DDA_DELAY` samples of delay; 0.1 s settle.
    """
    return SimulatedPlant(
        dda() if robot is None else robot,
        DDACascade.paper(),
        unmodeled=Unmodeled(
            friction=dda_friction(),
            counts_per_rev=DDA_COUNTS_PER_REV,
            tau_limit=np.full(2, DDA_TAU_REAL),
            current_lag=DDA_CURRENT_LAG,
            delay=DDA_DELAY,
        ),
        settle=0.1,
        warn=False,
    )
