"""Sampled joint trajectories: the one time-series container of preshape.

Time-series convention (used by every module): time is axis 0. A trajectory of
``n_samples`` samples of ``n_joints`` joints holds

* ``t``   shape ``(n_samples,)``, s, strictly increasing;
* ``q``   shape ``(n_samples, n_joints)``, rad (m for prismatic joints);
* ``qd``  shape ``(n_samples, n_joints)``, rad/s;
* ``qdd`` shape ``(n_samples, n_joints)``, rad/s², optional;
* ``tau`` shape ``(n_samples, n_joints)``, N·m, optional (nominal torques of a plan,
  measured torques of a run).

File formats
------------
CSV: one header row, then one row per sample. Columns, in this order::

    t, q1..qn, qd1..qdn, qdd1..qddn, tau1..taun

``qdd`` and ``tau`` columns are present only when the trajectory has them. Lines
starting with ``#`` are comments. JSON: an object ``{"t": [...], "q": [[...], ...],
"qd": ..., "qdd": ..., "tau": ..., "meta": {...}}`` with the arrays as nested lists.
Reading validates monotonic time, finite values and a consistent joint count, and errors
name the row (1-based, header is row 1) and the column.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO

import numpy as np

from .exceptions import InputError, TrajectoryFileError

if TYPE_CHECKING:
    from matplotlib.axes import Axes

_FIELDS = ("q", "qd", "qdd", "tau")
_OPTIONAL = ("qdd", "tau")


def _as_2d(name: str, value: Any, n_samples: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] != n_samples:
        raise InputError(f"{name}: expected shape ({n_samples}, n_joints), got shape {arr.shape}")
    return arr


@dataclass
class Trajectory:
    """A sampled joint trajectory (see the module docstring for the convention).

    Parameters
    ----------
    t : array_like, shape (n_samples,)
        Sample times, s, strictly increasing.
    q : array_like, shape (n_samples, n_joints)
        Joint positions, rad.
    qd : array_like, shape (n_samples, n_joints)
        Joint velocities, rad/s.
    qdd : array_like, shape (n_samples, n_joints), optional
        Joint accelerations, rad/s².
    tau : array_like, shape (n_samples, n_joints), optional
        Joint torques, N·m.
    meta : dict, optional
        Free-form, JSON-serializable metadata (units, source, solver statistics).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 1.0, 5)
    >>> traj = Trajectory(t, np.c_[t, 2 * t], np.ones((5, 2)) * [1.0, 2.0])
    >>> traj.n_joints, traj.n_samples
    (2, 5)
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray | None = None
    tau: np.ndarray | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1 or t.size < 1:
            raise InputError(f"t: expected shape (n_samples,), got shape {t.shape}")
        self.t = t
        n = t.size
        self.q = _as_2d("q", self.q, n)
        for name in ("qd", "qdd", "tau"):
            value = getattr(self, name)
            if value is None:
                if name == "qd":
                    raise InputError("qd: joint velocities are required")
                continue
            arr = _as_2d(name, value, n)
            if arr.shape[1] != self.q.shape[1]:
                raise InputError(f"{name}: has {arr.shape[1]} joints but q has {self.q.shape[1]}")
            setattr(self, name, arr)
        _check_finite_monotonic(self, where="array")

    # ------------------------------------------------------------------ shape
    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return self.t.size

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return self.q.shape[1]

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]``, s."""
        return float(self.t[-1] - self.t[0])

    def copy(self, **changes: Any) -> Trajectory:
        """A deep copy with some fields replaced (``traj.copy(q=new_q)``)."""
        kw = {name: getattr(self, name) for name in ("t", *_FIELDS)}
        kw = {k: (None if v is None else np.array(v, copy=True)) for k, v in kw.items()}
        kw["meta"] = json.loads(json.dumps(self.meta, default=_json_default))
        kw.update(changes)
        return Trajectory(**kw)

    # ------------------------------------------------------------- resampling
    def resample(self, dt: float, t0: float | None = None) -> Trajectory:
        """Resample onto a fixed control period.

        Positions and velocities are interpolated by cubic Hermite splines (positions
        with their velocities as slopes; velocities with accelerations as slopes when
        ``qdd`` is present, linearly otherwise); accelerations and torques, which are
        discontinuous at switching times, are interpolated linearly between samples
        (a sample exactly at a discontinuity keeps the value stored there). The new
        grid is ``t0 + k * dt`` up to and including the last time that fits.

        Parameters
        ----------
        dt : float
            Sample period, s, > 0.
        t0 : float, optional
            First sample time, s; default ``t[0]``.

        Returns
        -------
        Trajectory
            The resampled trajectory; ``meta`` is copied and ``meta["dt"]`` set.
        """
        if not np.isfinite(dt) or dt <= 0:
            raise InputError(f"dt: expected a positive sample period in s, got {dt}")
        t0 = float(self.t[0]) if t0 is None else float(t0)
        n = int(np.floor((self.t[-1] - t0) / dt + 1e-9)) + 1
        tn = t0 + dt * np.arange(max(n, 1))
        return self.sample(tn, meta={**self.meta, "dt": dt})

    def sample(self, tn: np.ndarray, meta: dict | None = None) -> Trajectory:
        """Evaluate the trajectory at times ``tn`` (shape ``(m,)``, s) by interpolation.

        Times outside ``[t[0], t[-1]]`` hold the end values (rest before and after).
        See :meth:`resample` for the interpolation rules.

        Parameters
        ----------
        tn : array_like, shape (m,)
            Sample times, s.
        meta : dict, optional
            Metadata of the result (default a copy of this trajectory's ``meta``).
        """
        tn = np.asarray(tn, dtype=float)
        tc = np.clip(tn, self.t[0], self.t[-1])
        q = _hermite(self.t, self.q, self.qd, tc)
        if self.qdd is not None:
            qd = _hermite(self.t, self.qd, self.qdd, tc)
        else:
            qd = _linear(self.t, self.qd, tc)
        outside = (tn < self.t[0]) | (tn > self.t[-1])
        qdd = None if self.qdd is None else _linear(self.t, self.qdd, tc)
        tau = None if self.tau is None else _linear(self.t, self.tau, tc)
        if outside.any():
            qd[outside] = 0.0
            if qdd is not None:
                qdd[outside] = 0.0
        return Trajectory(tn, q, qd, qdd, tau, meta=dict(self.meta if meta is None else meta))

    # -------------------------------------------------------------------- I/O
    def columns(self) -> list[str]:
        """CSV column names: ``t, q1..qn, qd1..qdn[, qdd1..qddn][, tau1..taun]``."""
        names = ["t"]
        for name in _FIELDS:
            if getattr(self, name) is not None:
                names += [f"{name}{j + 1}" for j in range(self.n_joints)]
        return names

    def to_array(self) -> np.ndarray:
        """All columns side by side, shape ``(n_samples, n_columns)``, see :meth:`columns`."""
        parts = [self.t[:, None]] + [getattr(self, n) for n in _FIELDS if getattr(self, n) is not None]
        return np.hstack(parts)

    def to_csv(self, path: str | os.PathLike) -> None:
        """Write a CSV file (atomically: an existing file is replaced only on success).

        Parameters
        ----------
        path : path-like
            The file; scalar and number-list metadata go into ``# key: value`` lines.
        """
        buf = io.StringIO()
        for key, value in self.meta.items():
            if isinstance(value, (str, int, float)) and "\n" not in str(value):
                buf.write(f"# {key}: {value}\n")
            elif _is_number_list(value):
                buf.write(f"# {key}: {json.dumps([float(v) for v in value])}\n")
        buf.write(",".join(self.columns()) + "\n")
        np.savetxt(buf, self.to_array(), delimiter=",", fmt="%.17g")
        atomic_write_text(path, buf.getvalue())

    def to_dict(self) -> dict:
        """JSON-serializable dict of the trajectory."""
        out: dict[str, Any] = {"t": self.t.tolist()}
        for name in _FIELDS:
            value = getattr(self, name)
            if value is not None:
                out[name] = value.tolist()
        out["meta"] = self.meta
        return out

    def to_json(self, path: str | os.PathLike) -> None:
        """Write a JSON file (atomically).

        Parameters
        ----------
        path : path-like
            The file.
        """
        atomic_write_text(path, json.dumps(self.to_dict(), default=_json_default))

    def save(self, path: str | os.PathLike) -> None:
        """Write CSV or JSON, chosen by the file extension (``.csv`` / ``.json``).

        Parameters
        ----------
        path : path-like
            The file, ending in ``.csv`` or ``.json``.

        Raises
        ------
        InputError
            Any other extension.
        """
        ext = Path(path).suffix.lower()
        if ext == ".csv":
            self.to_csv(path)
        elif ext == ".json":
            self.to_json(path)
        else:
            raise InputError(f"output file {path}: extension must be .csv or .json, got {ext!r}")

    @classmethod
    def from_csv(cls, path: str | os.PathLike, n_joints: int | None = None) -> Trajectory:
        """Read a CSV file written by :meth:`to_csv` (or by a robot, same columns).

        Parameters
        ----------
        path : path-like
            The file.
        n_joints : int, optional
            Expected joint count; a mismatch is an error.
        """
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise TrajectoryFileError(f"{path}: cannot read ({exc.strerror})") from None
        meta: dict[str, Any] = {}
        rows: list[tuple[int, list[str]]] = []
        header: list[str] | None = None
        header_row = 0
        for lineno, line in enumerate(text.splitlines(), start=1):
            s = line.strip()
            if not s:
                continue
            if s.startswith("#"):
                m = re.match(r"#\s*([^:]+):\s*(.*)", s)
                if m:
                    meta[m.group(1).strip()] = _parse_scalar(m.group(2).strip())
                continue
            cells = next(csv.reader([s]))
            if header is None:
                header = [c.strip() for c in cells]
                header_row = lineno
            else:
                rows.append((lineno, cells))
        if header is None:
            raise TrajectoryFileError(f"{path}: empty file, expected a header row")
        layout = _parse_header(path, header, header_row, n_joints)
        if not rows:
            raise TrajectoryFileError(f"{path}: no data rows after the header")
        data = np.empty((len(rows), len(header)))
        for i, (lineno, cells) in enumerate(rows):
            if len(cells) != len(header):
                raise TrajectoryFileError(
                    f"{path}: row {lineno} has {len(cells)} values, the header has {len(header)}"
                )
            for k, cell in enumerate(cells):
                try:
                    data[i, k] = float(cell)
                except ValueError:
                    raise TrajectoryFileError(
                        f"{path}: row {lineno}, column {header[k]!r}: not a number: {cell!r}"
                    ) from None
        linenos = [r[0] for r in rows]
        _check_rows(path, data, header, linenos)
        kw = {name: data[:, idx] for name, idx in layout.items()}
        kw["t"] = kw["t"][:, 0]
        return cls(meta=meta, **kw)

    @classmethod
    def from_json(cls, path: str | os.PathLike, n_joints: int | None = None) -> Trajectory:
        """Read a JSON file written by :meth:`to_json`.

        Parameters
        ----------
        path : path-like
            The file.
        n_joints : int, optional
            Expected joint count; a mismatch is an error.
        """
        path = Path(path)
        try:
            obj = json.loads(path.read_text())
        except OSError as exc:
            raise TrajectoryFileError(f"{path}: cannot read ({exc.strerror})") from None
        except json.JSONDecodeError as exc:
            raise TrajectoryFileError(f"{path}: invalid JSON at line {exc.lineno}: {exc.msg}") from None
        if not isinstance(obj, dict):
            raise TrajectoryFileError(f"{path}: expected a JSON object with keys t, q, qd")
        for key in ("t", "q", "qd"):
            if key not in obj:
                raise TrajectoryFileError(f"{path}: missing key {key!r}")
        try:
            t = np.asarray(obj["t"], dtype=float)
            arrays = {k: np.asarray(obj[k], dtype=float) for k in _FIELDS if obj.get(k) is not None}
        except (TypeError, ValueError) as exc:
            raise TrajectoryFileError(f"{path}: non-numeric or ragged array ({exc})") from None
        if t.ndim != 1:
            raise TrajectoryFileError(f"{path}: 't' must be a flat list")
        nj = arrays["q"].shape[1] if arrays["q"].ndim == 2 else 1
        if n_joints is not None and nj != n_joints:
            raise TrajectoryFileError(f"{path}: 'q' has {nj} joints, expected {n_joints}")
        for k, a in arrays.items():
            if a.ndim != 2 or a.shape != (t.size, nj):
                raise TrajectoryFileError(f"{path}: {k!r} has shape {a.shape}, expected ({t.size}, {nj})")
        names = ["t"] + [f"{k}{j + 1}" for k in arrays for j in range(nj)]
        data = np.hstack([t[:, None]] + list(arrays.values()))
        # JSON has no rows: report the sample index (1-based) as the row.
        _check_rows(path, data, names, list(range(1, t.size + 1)), row_word="sample")
        return cls(t, meta=dict(obj.get("meta") or {}), **arrays)

    @classmethod
    def load(cls, path: str | os.PathLike, n_joints: int | None = None) -> Trajectory:
        """Read CSV or JSON, chosen by the file extension.

        Parameters
        ----------
        path : path-like
            The file, ending in ``.csv`` or ``.json``.
        n_joints : int, optional
            Expected joint count; a mismatch is an error.
        """
        ext = Path(path).suffix.lower()
        if ext == ".csv":
            return cls.from_csv(path, n_joints)
        if ext == ".json":
            return cls.from_json(path, n_joints)
        raise TrajectoryFileError(f"{path}: extension must be .csv or .json, got {ext!r}")

    def plot(self, ax: Axes | None = None, field: str = "q") -> Axes:
        """Plot one field against time (lazy matplotlib import). Returns the axes.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on (default a new figure).
        field : {"q", "qd", "qdd", "tau"}, optional
            The field to plot, one line per joint (default ``"q"``).
        """
        if ax is None:
            import matplotlib.pyplot as plt

            _, ax = plt.subplots()
        values = getattr(self, field)
        if values is None:
            raise InputError(f"field: trajectory has no {field!r}")
        for j in range(self.n_joints):
            ax.plot(self.t, values[:, j], label=f"{field}{j + 1}")
        ax.set_xlabel("time [s]")
        ax.legend()
        return ax


# ----------------------------------------------------------------- helpers
def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename.

    An existing file is never left half-written: it is replaced only when the new
    content is complete.

    Parameters
    ----------
    path : path-like
        The file; missing parent directories are created.
    text : str
        The whole new content.
    """
    atomic_write(path, lambda fh: fh.write(text.encode()))


def _file_mode(path: Path) -> int:
    """Permissions for a new or replaced file: the old file's, else 0666 less the umask."""
    if path.exists():
        return path.stat().st_mode & 0o777
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write(path: str | os.PathLike, write: Callable[[BinaryIO], object]) -> None:
    """Write a file through a temporary file, fsync and a rename (see :func:`atomic_write_text`).

    Parameters
    ----------
    path : path-like
        The file; missing parent directories are created. It keeps its permissions when
        it exists; a new file gets the usual ``0666`` less the umask.
    write : callable
        ``write(fh)`` writes the whole content to the binary file object ``fh``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = _file_mode(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        if hasattr(os, "fchmod"):     # POSIX; on Windows only from Python 3.13
            os.fchmod(fd, mode)
        else:
            os.chmod(tmp, mode)
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def _is_number_list(value: Any) -> bool:
    return (
        isinstance(value, (list, tuple, np.ndarray))
        and len(value) > 0
        and all(
            isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool) for v in value
        )
    )


def _parse_scalar(text: str) -> Any:
    if text.startswith("[") and text.endswith("]"):
        try:
            value = json.loads(text)
        except ValueError:
            return text
        if _is_number_list(value):
            return [float(v) for v in value]
        return text
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def _parse_header(path, header, row, n_joints):
    if not header or header[0] != "t":
        raise TrajectoryFileError(f"{path}: row {row}, column 1: expected 't', got {header[:1]}")
    groups: dict[str, list[tuple[int, int]]] = {}
    for k, name in enumerate(header[1:], start=1):
        m = re.fullmatch(r"(qdd|qd|q|tau)(\d+)", name)
        if not m:
            raise TrajectoryFileError(
                f"{path}: row {row}, column {k + 1}: unknown column name {name!r} "
                "(expected q1.., qd1.., qdd1.., tau1..)"
            )
        groups.setdefault(m.group(1), []).append((int(m.group(2)), k))
    for key in ("q", "qd"):
        if key not in groups:
            raise TrajectoryFileError(f"{path}: header has no {key}1.. columns")
    nj = len(groups["q"])
    if n_joints is not None and nj != n_joints:
        raise TrajectoryFileError(f"{path}: header has {nj} joints (q columns), expected {n_joints}")
    layout = {}
    for key, cols in groups.items():
        idx = [j for j, _ in cols]
        if idx != list(range(1, nj + 1)):
            raise TrajectoryFileError(
                f"{path}: row {row}: columns {key}1..{key}{nj} expected in order, got "
                + ", ".join(f"{key}{j}" for j in idx)
            )
        layout[key] = [k for _, k in cols]
    layout["t"] = [0]
    return layout


def _check_rows(path, data, names, linenos, row_word="row"):
    bad = ~np.isfinite(data)
    if bad.any():
        i, k = np.argwhere(bad)[0]
        raise TrajectoryFileError(
            f"{path}: {row_word} {linenos[i]}, column {names[k]!r}: value {data[i, k]} is not finite"
        )
    dt = np.diff(data[:, 0])
    if (dt <= 0).any():
        i = int(np.argmax(dt <= 0)) + 1
        raise TrajectoryFileError(
            f"{path}: {row_word} {linenos[i]}, column 't': time {data[i, 0]:.9g} s does not "
            f"increase (previous {data[i - 1, 0]:.9g} s)"
        )


def _check_finite_monotonic(traj: Trajectory, where: str) -> None:
    names = ["t"] + [
        f"{n}{j + 1}" for n in _FIELDS if getattr(traj, n) is not None for j in range(traj.n_joints)
    ]
    _check_rows(where, traj.to_array(), names, list(range(traj.n_samples)), row_word="sample")


def _hermite(t: np.ndarray, y: np.ndarray, dy: np.ndarray, tn: np.ndarray) -> np.ndarray:
    """Cubic Hermite interpolation of ``y`` with slopes ``dy`` at times ``tn``."""
    if t.size == 1:
        return np.repeat(y, tn.size, axis=0)
    i = np.clip(np.searchsorted(t, tn, side="right") - 1, 0, t.size - 2)
    h = (t[i + 1] - t[i])[:, None]
    u = ((tn - t[i])[:, None]) / h
    h00 = 2 * u**3 - 3 * u**2 + 1
    h10 = u**3 - 2 * u**2 + u
    h01 = -2 * u**3 + 3 * u**2
    h11 = u**3 - u**2
    return h00 * y[i] + h10 * h * dy[i] + h01 * y[i + 1] + h11 * h * dy[i + 1]


def _linear(t: np.ndarray, y: np.ndarray, tn: np.ndarray) -> np.ndarray:
    if t.size == 1:
        return np.repeat(y, tn.size, axis=0)
    return np.stack([np.interp(tn, t, y[:, j]) for j in range(y.shape[1])], axis=1)
