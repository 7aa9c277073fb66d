"""The figures of ``preshape demo`` (matplotlib through :mod:`preshape.plotting`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..exceptions import InputError
from ..paths.base import JointPath
from ..plotting import figure
from ..robots.base import Robot
from ..robots.planar import PlanarArm
from ..trajectory import Trajectory

if TYPE_CHECKING:
    from matplotlib.figure import Figure


LABELS = {
    "dda_no_ps": "NO PS",
    "dda_ps": "PS",
    "dda_opt": "OPT",
    "dda_ps_fric": "PS/FRIC",
    "dda_opt_fric": "OPT/FRIC",
    "dda_ident": "IDENT/FRIC (beyond)",
    "dda_opt_fric_delay": "OPT/FRIC, delay modelled (beyond)",
    "dda_opt_fric_drive": "OPT/FRIC, drive modelled: delay and current lag (beyond)",
    "dda_b_no_ps": "path B: NO PS",
    "dda_transfer": "path B: OPT/FRIC from path A",
    "dda_b_opt": "path B: OPT/FRIC learned on B",
    "adept_no_ps": "NO PS",
    "adept_opt": "OPT (learned PD)",
    "adept_table3": "PS with the paper's Table 3 gains (as SI)",
    "adept_stiff_no_ps": "other model (stiff, streamed): NO PS",
    "adept_stiff_opt": "other model (stiff, streamed): OPT (learned PD)",
    "adept_stiff_opt_sent": "other model (stiff, streamed): OPT, reference sent one update early (beyond)",
}
DDA_CASES = ["dda_no_ps", "dda_ps", "dda_opt", "dda_ps_fric", "dda_opt_fric"]


def _speed(robot, traj):
    return np.linalg.norm(robot.tool_velocity(traj.q, traj.qd), axis=1)


def _arclen(robot, traj):
    p = robot.forward_kinematics(traj.q)
    return np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))]


def fig_path(robot: PlanarArm, path: JointPath, desired: Trajectory) -> Figure:
    """The path in the workspace with five arm poses along it (Fig. 4).

    Parameters
    ----------
    robot : PlanarArm
        The arm (drawn from its links ``l1`` and tool point).
    path : JointPath
        The path; its tool points are drawn, cm.
    desired : Trajectory
        Desired joint positions, shape (n_samples, n_joints), rad; five poses are drawn.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = figure(figsize=(5.5, 5))
    ax = fig.add_subplot()
    s = np.linspace(0, path.length, 400)
    p = path.tool_points(s)
    ax.plot(p[:, 0] * 100, p[:, 1] * 100, "k-", lw=2, label="path")
    for k in np.linspace(0, desired.n_samples - 1, 5).astype(int):
        q = desired.q[k : k + 1]
        a = robot._abs(q)[0] if hasattr(robot, "_abs") else q[0]
        elbow = robot.l1 * np.array([np.cos(a[0]), np.sin(a[0])])
        tip = robot.forward_kinematics(q)[0]
        ax.plot(
            [0, elbow[0] * 100, tip[0] * 100],
            [0, elbow[1] * 100, tip[1] * 100],
            "o-",
            color="0.6",
            lw=1,
            ms=3,
        )
    ax.plot(p[0, 0] * 100, p[0, 1] * 100, "go", label="start")
    ax.plot(p[-1, 0] * 100, p[-1, 1] * 100, "rs", label="end")
    ax.set_aspect("equal")
    ax.set_xlabel("x [cm]")
    ax.set_ylabel("y [cm]")
    ax.set_title(f"Path in workspace ({path.length:.2f} m)")
    ax.legend()
    return fig


def fig_speed(robot: Robot, desired: Trajectory, runs: dict, title: str) -> Figure:
    """Nominal and actual tip speed (m/s) against distance along the path (cm) (Figs. 5, 11).

    Parameters
    ----------
    robot : Robot
        Gives the tool point and its velocity.
    desired : Trajectory
        The nominal trajectory, shape (n_samples, n_joints), rad and rad/s.
    runs : dict of str to Trajectory
        Measured runs by legend label, each shape (K, n_joints), rad and rad/s.
    title : str
        Axes title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = figure(figsize=(7, 4))
    ax = fig.add_subplot()
    ax.plot(_arclen(robot, desired) * 100, _speed(robot, desired), "k-", lw=2, label="nominal")
    for label, run in runs.items():
        ax.plot(_arclen(robot, run) * 100, _speed(robot, run), lw=1, label=label)
    ax.set_xlabel("distance along path [cm]")
    ax.set_ylabel("tip speed [m/s]")
    ax.set_title(title)
    ax.legend()
    return fig


def fig_torques(desired: Trajectory, run: Trajectory, title: str, limit: float | None = None
                ) -> Figure:
    """Nominal and actual torques per joint against time (Figs. 6, 7, 9).

    Parameters
    ----------
    desired : Trajectory
        The nominal trajectory; its ``tau``, shape (n_samples, n_joints), N·m, is drawn.
    run : Trajectory
        The measured run; its ``tau``, shape (K, n_joints), N·m, when measured.
    title : str
        Figure title.
    limit : float, optional
        Symmetric torque limit drawn as dotted lines, N·m.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if desired.tau is None:
        raise InputError("desired: fig_torques needs the nominal torques tau")
    fig = figure(figsize=(9, 3.6))
    for j in range(desired.n_joints):
        ax = fig.add_subplot(1, desired.n_joints, j + 1)
        ax.plot(desired.t, desired.tau[:, j], "k-", lw=1.5, label="nominal $u_d$")
        if run.tau is not None:
            ax.plot(run.t, run.tau[:, j], lw=0.8, label="actual (torque monitor)")
        _torque_axes(ax, j, limit)
    fig.suptitle(title)
    return fig


def _torque_axes(ax, j: int, limit: float | None) -> None:
    """Joint ``j``'s torque panel: the limit's dotted lines, labels, title, legend on the first."""
    if limit is not None:
        for v in (-limit, limit):
            ax.axhline(v, color="r", ls=":", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("torque [N·m]")
    ax.set_title(f"Torque {j + 1}")
    if j == 0:
        ax.legend(fontsize=8)


def fig_plan_torques(plans: dict, title: str, limit: float | None = None) -> Figure:
    """Nominal torques of several plans per joint against time.

    Parameters
    ----------
    plans : dict of str to Trajectory
        Desired trajectories by legend label; each ``tau``, shape (n_samples, n_joints),
        N·m.
    title : str
        Figure title.
    limit : float, optional
        Symmetric torque limit drawn as dotted lines, N·m.

    Returns
    -------
    matplotlib.figure.Figure
    """
    first = next(iter(plans.values()))
    fig = figure(figsize=(9, 3.6))
    for j in range(first.n_joints):
        ax = fig.add_subplot(1, first.n_joints, j + 1)
        for label, tr in plans.items():
            if tr.tau is None:
                raise InputError(f"plans[{label!r}]: fig_plan_torques needs the nominal torques tau")
            ax.plot(tr.t, tr.tau[:, j], lw=1.2, label=label)
        _torque_axes(ax, j, limit)
    fig.suptitle(title)
    return fig


def fig_summary(cases: dict, paper: dict) -> Figure:
    """Maximum and mean geometric error (mm) per DDA case, beside the paper's (Fig. 10).

    Parameters
    ----------
    cases : dict
        Case key -> metrics with ``max_geometric_mm`` and ``mean_geometric_mm``, mm, for
        every key of :data:`DDA_CASES`.
    paper : dict
        The paper's numbers in the same form (:data:`preshape.demo.PAPER`); missing ones
        are left out.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = figure(figsize=(7.5, 4))
    ax = fig.add_subplot()
    x = np.arange(len(DDA_CASES))
    w = 0.2
    for i, (key, lab) in enumerate((("max_geometric_mm", "max (sim)"), ("mean_geometric_mm", "mean (sim)"))):
        ax.bar(x + (i - 1.5) * w, [cases[c][key] for c in DDA_CASES], w, label=lab)
    for i, (key, lab) in enumerate(
        (("max_geometric_mm", "max (paper)"), ("mean_geometric_mm", "mean (paper)"))
    ):
        vals = [paper.get(c, {}).get(key, np.nan) for c in DDA_CASES]
        ax.bar(x + (i + 0.5) * w, vals, w, label=lab, hatch="//", alpha=0.6)
    ax.set_xticks(x, [LABELS[c] for c in DDA_CASES])
    ax.set_yscale("log")
    ax.set_ylabel("geometric error [mm] (log scale)")
    ax.set_title("DDA: geometric error per case (Fig. 10)")
    ax.legend(fontsize=8)
    return fig
