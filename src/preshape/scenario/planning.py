"""The ``[plan]`` table's limits: planning limits apart from the robot's hardware limits.

``[robot.limits]`` (and the robot file) give the hardware limits; the plan uses
``torque_fraction`` and ``velocity_fraction`` of them (defaults
:data:`~preshape.timeopt.constraints.DEFAULT_HEADROOM`, sized in ``docs/scenario.md``), or
absolute planning limits ``tau_max``/``tau_min``/``qd_max`` that must lie within the
hardware's, plus optional ``qdd_max`` (rad/s²) and ``tool_speed`` (m/s), and the
third-order limits ``torque_rate`` (N·m/s) and ``jerk`` (rad/s³), per joint or one number
(:mod:`preshape.timeopt.third_order`; with either, :func:`preshape.timeopt.solve` plans
with the smooth solver, ``docs/smooth.md``). ``reference_speed_fraction`` keeps the
reference that the ``[preshape]`` position servo needs within that fraction of the
hardware speed limits (:class:`~preshape.timeopt.third_order.ServoReferenceSpeedLimit`,
also third order).
"""

from __future__ import annotations

import numpy as np

from ..controllers.base import Controller
from ..controllers.linear import PositionServo
from ..robots.base import Robot
from ..timeopt.constraints import (DEFAULT_HEADROOM, Constraint, JointAccelerationLimit,
                                   JointTorqueLimit, JointVelocityLimit, ToolSpeedLimit)
from ..timeopt.third_order import (JointJerkLimit, JointTorqueRateLimit, ServoReferenceSpeedLimit,
                                   ThirdOrderConstraint)
from .fields import Fields

#: The ``[plan]`` keys read here.
LIMIT_KEYS = ("torque_fraction", "velocity_fraction", "tau_max", "tau_min", "qd_max", "qdd_max",
              "tool_speed", "torque_rate", "jerk", "reference_speed_fraction")


def plan_constraints(plan: Fields, robot: Robot,
                     model: Controller | None = None) -> list[Constraint | ThirdOrderConstraint]:
    """The constraints of ``[plan]`` for ``robot`` (validated; errors name the field).

    Parameters
    ----------
    plan : Fields
        The ``[plan]`` table.
    robot : Robot
        The scenario's robot; its ``limits`` are the hardware limits.
    model : controller, optional
        The ``[preshape]`` controller model; ``reference_speed_fraction`` needs a
        :class:`~preshape.controllers.PositionServo`.

    Returns
    -------
    list of Constraint or ThirdOrderConstraint
        A :class:`~preshape.timeopt.constraints.JointTorqueLimit`, a
        :class:`~preshape.timeopt.constraints.JointVelocityLimit` where the robot has a
        finite speed limit, the optional acceleration and tool-speed limits, and the
        optional :class:`~preshape.timeopt.third_order.JointTorqueRateLimit` and
        :class:`~preshape.timeopt.third_order.JointJerkLimit`, and the optional
        :class:`~preshape.timeopt.third_order.ServoReferenceSpeedLimit`.
    """
    n = robot.n_joints
    hw = robot.limits
    cons: list[Constraint | ThirdOrderConstraint] = []
    tau_max = plan.vec("tau_max", n, positive=True)
    tau_min = plan.vec("tau_min", n)
    if (tau_max is not None or tau_min is not None) and plan.has("torque_fraction"):
        plan.fail("torque_fraction", "give either planning torques (tau_max, tau_min) or "
                                     "torque_fraction, not both")
    if tau_max is None and tau_min is None:
        tf = _fraction(plan, "torque_fraction", DEFAULT_HEADROOM["torque_fraction"])
        cons.append(JointTorqueLimit(fraction=tf))
    else:
        hi = hw.tau_max if tau_max is None else tau_max
        lo = (-hi if tau_max is not None else hw.tau_min) if tau_min is None else tau_min
        for key, val, bound, above in (("tau_max", hi, hw.tau_max, True),
                                       ("tau_min", lo, hw.tau_min, False)):
            for j in range(n):
                if (val[j] > bound[j]) if above else (val[j] < bound[j]):
                    plan.fail(key, f"joint {j + 1} plans at {val[j]:g} N·m, beyond its hardware "
                                   f"limit {bound[j]:g} N·m (robot.limits.{key})")
        for j in range(n):
            if not lo[j] < hi[j]:
                plan.fail("tau_min", f"joint {j + 1}: {lo[j]:g} N·m is not below tau_max "
                                     f"{hi[j]:g} N·m")
        cons.append(JointTorqueLimit(lo, hi))
    qd_max = plan.vec("qd_max", n, positive=True)
    if qd_max is not None and plan.has("velocity_fraction"):
        plan.fail("velocity_fraction", "give either planning speeds (qd_max) or "
                                       "velocity_fraction, not both")
    if qd_max is None:
        vf = _fraction(plan, "velocity_fraction", DEFAULT_HEADROOM["velocity_fraction"])
        if np.isfinite(hw.qd_max).any():
            cons.append(JointVelocityLimit(fraction=vf))
    else:
        for j in range(n):
            if qd_max[j] > hw.qd_max[j]:
                plan.fail("qd_max", f"joint {j + 1} plans at {qd_max[j]:g} rad/s, beyond its "
                                    f"hardware limit {hw.qd_max[j]:g} rad/s (robot.limits.qd_max)")
        cons.append(JointVelocityLimit(qd_max))
    qdd_max = plan.vec("qdd_max", n, positive=True)
    if qdd_max is not None:
        cons.append(JointAccelerationLimit(qdd_max))
    if plan.has("tool_speed"):
        cons.append(ToolSpeedLimit(plan.num("tool_speed", positive=True)))
    torque_rate = plan.vec("torque_rate", n, positive=True)
    if torque_rate is not None:
        cons.append(JointTorqueRateLimit(torque_rate))
    jerk = plan.vec("jerk", n, positive=True)
    if jerk is not None:
        cons.append(JointJerkLimit(jerk))
    if plan.has("reference_speed_fraction"):
        cons.append(_reference_speed(plan, robot, model))
    return cons


def _reference_speed(plan: Fields, robot: Robot, model: Controller | None) -> ServoReferenceSpeedLimit:
    """``reference_speed_fraction``: the servo's preshaped reference within the speed limits."""
    key = "reference_speed_fraction"
    f = _fraction(plan, key, 1.0)
    if not isinstance(model, PositionServo):
        got = "none" if model is None else f"a {type(model).__name__}"
        plan.fail(key, f"needs a [preshape] controller of type 'servo' (its kp, kv set the "
                       f"reference's lead); the scenario has {got}")
    qd = np.asarray(robot.limits.qd_max, float)
    for j in range(robot.n_joints):
        if not np.isfinite(qd[j]):
            plan.fail(key, f"joint {j + 1} has no speed limit (robot.limits.qd_max is inf); give "
                           f"one in [robot.limits] qd_max")
    return ServoReferenceSpeedLimit(model.kp, model.kv, qd_max=qd, fraction=f)


def _fraction(plan: Fields, key: str, default: float) -> float:
    f = plan.num(key, default, positive=True)
    if f > 1:
        plan.fail(key, f"expected a fraction in (0, 1] of the hardware limits, got {f:g}")
    return f
