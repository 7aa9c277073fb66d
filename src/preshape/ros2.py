"""ROS 2 trajectory messages as YAML: a ``trajectory_msgs/JointTrajectory``, as the
``trajectory`` of a ``control_msgs/FollowJointTrajectory`` goal.

The file :func:`joint_trajectory_yaml` writes is the goal itself, so a ROS 2 user sends
it as it is::

    ros2 action send_goal /joint_trajectory_controller/follow_joint_trajectory \\
        control_msgs/action/FollowJointTrajectory "$(cat reference.yaml)"

(the goal's tolerances are left to the controller's defaults)::

    # preshape trajectory: trajectory_msgs/JointTrajectory (a FollowJointTrajectory goal)
    # dt: 0.002
    trajectory:
      header:
        stamp: {sec: 0, nanosec: 0}
        frame_id: ''
      joint_names: ['shoulder_pan_joint', ...]
      points:
      - positions: [...]                  # rad (m for a prismatic joint)
        velocities: [...]                 # rad/s
        accelerations: [...]              # rad/s², or [] when the trajectory has none
        effort: []
        time_from_start: {sec: 0, nanosec: 2000000}

The message's fields (``trajectory_msgs/JointTrajectoryPoint``): ``positions``,
``velocities``, ``accelerations``, ``effort`` (float64 lists in ``joint_names`` order) and
``time_from_start`` (``builtin_interfaces/Duration``: int32 ``sec``, uint32 ``nanosec``
< 10^9). A point gives positions with velocities (and accelerations), or positions with
effort, never both: preshape writes ``effort: []``, so a ``joint_trajectory_controller``
interpolates with quintic splines through every point. A zero header stamp means "start
now". Numbers are written so that YAML 1.1 readers (PyYAML, which ROS 2's command-line
tools use) read them as floats: always with a decimal point (``1.0e-05``, not ``1e-05``).

:func:`parse_joint_trajectory` reads such a goal back, a bare ``JointTrajectory`` (the
``trajectory`` table alone), or what ``ros2 topic echo --once`` prints (block style, one
document ending in ``---``), in block or flow style. It reads the subset of YAML these
messages use: mappings, sequences, flow collections, plain and quoted scalars, comments.
Anything else — anchors, tags, multi-line strings, a second document — is refused with
the line. Unknown keys are refused with the nearest valid name.
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .exceptions import TrajectoryFileError

__all__ = ["JointTrajectoryData", "duration", "joint_trajectory_yaml", "parse_joint_trajectory"]

#: Deepest nesting of YAML collections read (a message nests five levels).
MAX_DEPTH = 32

_GOAL_KEYS = ("trajectory", "multi_dof_trajectory", "path_tolerance", "component_path_tolerance",
              "goal_tolerance", "component_goal_tolerance", "goal_time_tolerance")
_TRAJECTORY_KEYS = ("header", "joint_names", "points")
_POINT_KEYS = ("positions", "velocities", "accelerations", "effort", "time_from_start")
_DURATION_KEYS = ("sec", "nanosec")
_HEADER_KEYS = ("stamp", "frame_id")


@dataclass
class JointTrajectoryData:
    """The arrays of a ``JointTrajectory`` message (time axis 0).

    Attributes
    ----------
    t : ndarray, shape (n_points,)
        ``time_from_start`` of each point, s.
    q, qd : ndarray, shape (n_points, n_joints)
        Positions (rad) and velocities (rad/s).
    qdd : ndarray, shape (n_points, n_joints), or None
        Accelerations, rad/s², when the points have them.
    effort : ndarray, shape (n_points, n_joints), or None
        Efforts, N·m, when the points have them.
    joint_names : list of str
        The message's ``joint_names``.
    comments : dict of str to str
        ``# key: value`` comment lines before the document (preshape's metadata).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray | None
    effort: np.ndarray | None
    joint_names: list[str]
    comments: dict[str, str] = field(default_factory=dict)


def duration(t: float) -> tuple[int, int]:
    """A time in s as a ROS 2 ``builtin_interfaces/Duration`` ``(sec, nanosec)``.

    Parameters
    ----------
    t : float
        Time, s, >= 0 and below 2^31 s.

    Returns
    -------
    sec : int
        Whole seconds.
    nanosec : int
        Nanoseconds, ``0 <= nanosec < 10**9`` (the time rounded to the nearest ns).
    """
    ns = round(float(t) * 1e9)
    return ns // 1_000_000_000, ns % 1_000_000_000


def _float(x: float) -> str:
    """A float YAML 1.1 reads as a float: shortest round trip, always with a decimal point."""
    text = repr(float(x))
    if "e" in text and "." not in text:
        mant, exp = text.split("e")
        text = f"{mant}.0e{exp}"
    if "e" in text and text.split("e")[1][0] not in "+-":
        mant, exp = text.split("e")
        text = f"{mant}e+{exp}"
    return text


def _quote(s: str) -> str:
    return "'" + s.replace("'", "''") + "'"


def joint_trajectory_yaml(t: np.ndarray, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray | None = None,
                          joint_names: list[str] | None = None,
                          comments: dict[str, str] | None = None) -> str:
    """A ``FollowJointTrajectory`` goal holding a ``JointTrajectory``, as YAML text.

    Parameters
    ----------
    t : array_like, shape (n_points,)
        ``time_from_start`` of each point, s, >= 0, strictly increasing (by at least 1 ns).
    q, qd : array_like, shape (n_points, n_joints)
        Positions (rad) and velocities (rad/s).
    qdd : array_like, shape (n_points, n_joints), optional
        Accelerations, rad/s² (``accelerations: []`` without them).
    joint_names : list of str, optional
        The controller's joint names, in column order (default ``joint1``, ``joint2``...).
    comments : dict of str to str, optional
        ``# key: value`` lines written before the document.

    Returns
    -------
    str
        The YAML document (see the module docstring).

    Raises
    ------
    TrajectoryFileError
        Times that are negative, not increasing once rounded to ns, or beyond 2^31 s;
        joint names that are not as many as the joints, not unique, or empty.
    """
    t = np.asarray(t, dtype=float)
    q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    n = q.shape[1]
    names = [f"joint{j + 1}" for j in range(n)] if joint_names is None else list(joint_names)
    if len(names) != n or len(set(names)) != n or not all(isinstance(s, str) and s for s in names):
        raise TrajectoryFileError(f"joint_names: expected {n} distinct non-empty names, got {names!r}")
    if t.size and (t[0] < 0 or t[-1] >= 2**31):
        raise TrajectoryFileError(f"time_from_start: times must lie in [0, 2^31) s, got "
                                  f"[{t[0]:.9g}, {t[-1]:.9g}] s")
    stamps = [duration(x) for x in t]
    ns = [s * 1_000_000_000 + n_ for s, n_ in stamps]
    for k in range(1, len(ns)):
        if ns[k] <= ns[k - 1]:
            raise TrajectoryFileError(f"time_from_start: point {k + 1} at {t[k]:.12g} s is not after "
                                      f"point {k} at {t[k - 1]:.12g} s once rounded to ns")
    out = [f"# {key}: {value}" for key, value in (comments or {}).items()]
    out += ["trajectory:", "  header:", "    stamp: {sec: 0, nanosec: 0}", "    frame_id: ''",
            "  joint_names: [" + ", ".join(_quote(s) for s in names) + "]", "  points:"]

    def row(a) -> str:
        return "[" + ", ".join(_float(x) for x in a) + "]"

    for k, (sec, nsec) in enumerate(stamps):
        out.append(f"  - positions: {row(q[k])}")
        out.append(f"    velocities: {row(qd[k])}")
        out.append(f"    accelerations: {row(qdd[k]) if qdd is not None else '[]'}")
        out.append("    effort: []")
        out.append(f"    time_from_start: {{sec: {sec}, nanosec: {nsec}}}")
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------- reading
class _Error(Exception):
    def __init__(self, line: int, msg: str) -> None:
        super().__init__(msg)
        self.line, self.msg = line, msg


_INT = re.compile(r"[-+]?[0-9]+")
_FLOAT = re.compile(r"[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?")
_SPECIAL = {".inf": math.inf, "+.inf": math.inf, "-.inf": -math.inf, ".nan": math.nan,
            ".Inf": math.inf, "-.Inf": -math.inf, ".NaN": math.nan, ".INF": math.inf,
            "-.INF": -math.inf, ".NAN": math.nan}


def _scalar(text: str, line: int) -> Any:
    """A plain or quoted YAML scalar: int, float, bool, None or str."""
    if text.startswith("'"):
        if len(text) < 2 or not text.endswith("'"):
            raise _Error(line, f"unterminated quoted string {text[:40]!r}")
        return text[1:-1].replace("''", "'")
    if text.startswith('"'):
        if len(text) < 2 or not text.endswith('"'):
            raise _Error(line, f"unterminated quoted string {text[:40]!r}")
        import json

        try:
            return json.loads(text)
        except ValueError:
            raise _Error(line, f"bad escape in {text[:40]!r}") from None
    if text[:1] in ("&", "*", "!", "|", ">", "%", "@", "`"):
        raise _Error(line, f"{text[:40]!r}: anchors, aliases, tags and block scalars are not read")
    if text in ("~", "null", "Null", "NULL", ""):
        return None
    if text in ("true", "True", "TRUE"):
        return True
    if text in ("false", "False", "FALSE"):
        return False
    if _INT.fullmatch(text):
        return int(text)
    if _FLOAT.fullmatch(text):
        return float(text)
    if text in _SPECIAL:
        return _SPECIAL[text]
    return text


class _Flow:
    """Flow collections ``[a, b]``, ``{k: v}`` (possibly nested, on several lines)."""

    def __init__(self, text: str, line: int, depth: int) -> None:
        self.s, self.i, self.line, self.depth0 = text, 0, line, depth

    def ws(self) -> None:
        while self.i < len(self.s) and self.s[self.i] in " \t\n":
            self.i += 1

    def value(self, depth: int) -> Any:
        if depth > MAX_DEPTH:
            raise _Error(self.line, f"collections nested deeper than {MAX_DEPTH} levels")
        self.ws()
        c = self.s[self.i:self.i + 1]
        if c == "[":
            self.i += 1
            items: list = []
            self.ws()
            if self.s[self.i:self.i + 1] == "]":
                self.i += 1
                return items
            while True:
                items.append(self.value(depth + 1))
                self.ws()
                c = self.s[self.i:self.i + 1]
                self.i += 1
                if c == "]":
                    return items
                if c != ",":
                    raise _Error(self.line, "expected ',' or ']' in a flow sequence")
        if c == "{":
            self.i += 1
            table: dict = {}
            self.ws()
            if self.s[self.i:self.i + 1] == "}":
                self.i += 1
                return table
            while True:
                self.ws()
                key = self.plain(":")
                if self.s[self.i:self.i + 1] != ":":
                    raise _Error(self.line, f"expected 'key: value' in a flow mapping, got {key!r}")
                self.i += 1
                if key in table:
                    raise _Error(self.line, f"duplicate key {key!r}")
                table[key] = self.value(depth + 1)
                self.ws()
                c = self.s[self.i:self.i + 1]
                self.i += 1
                if c == "}":
                    return table
                if c != ",":
                    raise _Error(self.line, "expected ',' or '}' in a flow mapping")
        if c in ("'", '"'):
            j = self.i + 1
            while j < len(self.s):
                if self.s[j] == c and not (c == '"' and self.s[j - 1] == "\\"):
                    if c == "'" and self.s[j + 1:j + 2] == "'":
                        j += 2
                        continue
                    break
                j += 1
            text, self.i = self.s[self.i:j + 1], j + 1
            return _scalar(text, self.line)
        if not c:
            raise _Error(self.line, "unexpected end of a flow collection")
        return _scalar(self.plain(",]}"), self.line)

    def plain(self, stops: str) -> str:
        j = self.i
        while j < len(self.s) and self.s[j] not in stops + "\n" and self.s[j] not in "[]{}":
            j += 1
        text, self.i = self.s[self.i:j].strip(), j
        if not text and stops == ":":
            raise _Error(self.line, "empty key in a flow mapping")
        return text


def _open_brackets(text: str) -> int:
    """Brackets ``[``/``{`` opened and not closed in ``text`` (outside quotes)."""
    depth, quote = 0, None
    for c in text:
        if quote:
            if c == quote:
                quote = None
        elif c in ("'", '"'):
            quote = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
    return depth


def _strip_comment(text: str) -> str:
    """``text`` without a trailing ``# comment`` (outside quotes)."""
    quote = None
    for k, c in enumerate(text):
        if quote:
            if c == quote:
                quote = None
        elif c in ("'", '"'):
            quote = c
        elif c == "#" and (k == 0 or text[k - 1] in " \t"):
            return text[:k].rstrip()
    return text.rstrip()


def _split_key(text: str) -> tuple[str, str] | None:
    """``key: rest`` (the key unquoted), or None when the line is not a mapping entry."""
    if text[:1] in "[{":
        return None
    if text[:1] in ("'", '"'):
        end = text.find(text[0], 1)
        if end > 0 and text[end + 1:end + 2] == ":" and text[end + 2:end + 3] in ("", " "):
            return text[1:end], text[end + 2:].strip()
        return None
    m = re.match(r"([^:\s][^:]*?)\s*:(\s+|$)", text)
    if not m:
        return None
    return m.group(1), text[m.end():].strip()


class _Block:
    """Block mappings and sequences, indentation-structured."""

    def __init__(self, lines: list[tuple[int, int, str]]) -> None:
        self.lines = lines

    def flow_or_scalar(self, k: int, text: str, depth: int) -> tuple[Any, int]:
        """A value on line ``k``; a flow collection may continue on the next lines."""
        line = self.lines[k][0]
        if text[:1] not in "[{":
            return _scalar(text, line), k + 1
        buf, j = text, k + 1
        while _open_brackets(buf) > 0 and j < len(self.lines):
            buf += " " + self.lines[j][2]
            j += 1
        f = _Flow(buf, line, depth)
        v = f.value(depth)
        f.ws()
        if f.i != len(buf):
            raise _Error(line, f"unexpected text after a flow collection: {buf[f.i:][:40]!r}")
        return v, j

    def node(self, k: int, depth: int) -> tuple[Any, int]:
        if depth > MAX_DEPTH:
            raise _Error(self.lines[k][0], f"collections nested deeper than {MAX_DEPTH} levels")
        _, indent, text = self.lines[k]
        if text == "-" or text.startswith("- "):
            return self.sequence(k, indent, depth)
        if _split_key(text) is not None:
            return self.mapping(k, indent, depth)
        value, j = self.flow_or_scalar(k, text, depth)
        return value, j

    def child(self, k: int, indent: int, depth: int, seq_ok: bool) -> tuple[Any, int]:
        """The block under a ``key:`` or ``-`` line ``k - 1`` of indentation ``indent``."""
        if k < len(self.lines):
            _, ind, text = self.lines[k]
            if ind > indent or (seq_ok and ind == indent and (text == "-" or text.startswith("- "))):
                return self.node(k, depth + 1)
        return None, k

    def mapping(self, k: int, indent: int, depth: int) -> tuple[dict, int]:
        out: dict = {}
        while k < len(self.lines):
            line, ind, text = self.lines[k]
            if ind < indent:
                break
            if ind > indent:
                raise _Error(line, "unexpected indentation")
            kv = _split_key(text)
            if kv is None:
                if text == "-" or text.startswith("- "):
                    break
                raise _Error(line, f"expected 'key: value', got {text[:40]!r}")
            key, rest = kv
            if key in out:
                raise _Error(line, f"duplicate key {key!r}")
            if rest:
                out[key], k = self.flow_or_scalar(k, rest, depth)
            else:
                out[key], k = self.child(k + 1, indent, depth, seq_ok=True)
        return out, k

    def sequence(self, k: int, indent: int, depth: int) -> tuple[list, int]:
        out: list = []
        while k < len(self.lines):
            line, ind, text = self.lines[k]
            if ind != indent or not (text == "-" or text.startswith("- ")):
                if ind > indent:
                    raise _Error(line, "unexpected indentation")
                break
            rest = text[1:].lstrip()
            if not rest:
                value, k = self.child(k + 1, indent, depth, seq_ok=False)
                out.append(value)
                continue
            col = ind + len(text) - len(rest)
            self.lines[k] = (line, col, rest)   # the item's content, at its own column
            if rest == "-" or rest.startswith("- ") or _split_key(rest) is not None:
                value, k = self.node(k, depth + 1)
            else:
                value, k = self.flow_or_scalar(k, rest, depth + 1)
            out.append(value)
        return out, k


def _parse_yaml(text: str) -> tuple[Any, dict[str, str]]:
    """The one document of ``text`` and the ``# key: value`` comments before it."""
    lines: list[tuple[int, int, str]] = []
    comments: dict[str, str] = {}
    docs = 0
    for lineno, raw in enumerate(text.splitlines(), start=1):
        if "\t" in raw[: len(raw) - len(raw.lstrip())]:
            raise _Error(lineno, "a tab in the indentation (YAML indents with spaces)")
        stripped = raw.strip()
        if not lines and stripped.startswith("#"):
            m = re.match(r"#\s*([^:]+):\s*(.*)", stripped)
            if m:
                comments[m.group(1).strip()] = m.group(2).strip()
            continue
        if stripped in ("---", "...") or stripped.startswith("--- "):
            if lines:
                docs += 1
            continue
        if stripped.startswith("%"):
            raise _Error(lineno, "YAML directives are not read")
        content = _strip_comment(raw)
        if not content.strip():
            continue
        if docs:
            raise _Error(lineno, "a second YAML document (give one message per file)")
        lines.append((lineno, len(content) - len(content.lstrip()), content.strip()))
    if not lines:
        raise _Error(0, "no YAML document")
    block = _Block(lines)
    value, k = block.node(0, 0)
    if k < len(lines):
        raise _Error(lines[k][0], f"unexpected text {lines[k][2][:40]!r} (check the indentation)")
    return value, comments


def _table(obj: Any, keys: tuple[str, ...], where: str) -> dict:
    if not isinstance(obj, dict):
        raise _Error(0, f"{where}: expected a mapping, got {_show(obj)}")
    for key in obj:
        if key not in keys:
            close = difflib.get_close_matches(str(key), keys, n=1, cutoff=0.6)
            hint = f"did you mean {close[0]!r}?" if close else f"expected {', '.join(keys)}"
            raise _Error(0, f"{where}.{key}: unknown field; {hint}")
    return obj


def _show(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _floats(v: Any, where: str) -> list[float]:
    if not isinstance(v, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                          for x in v):
        raise _Error(0, f"{where}: expected a list of numbers, got {_show(v)}")
    return [float(x) for x in v]


def _duration(v: Any, where: str) -> float:
    d = _table(v, _DURATION_KEYS, where)
    sec, nsec = d.get("sec", 0), d.get("nanosec", 0)
    for name, x in (("sec", sec), ("nanosec", nsec)):
        if isinstance(x, bool) or not isinstance(x, int):
            raise _Error(0, f"{where}.{name}: expected a whole number, got {_show(x)}")
    if not (0 <= nsec < 1_000_000_000):
        raise _Error(0, f"{where}.nanosec: must be in [0, 10^9), got {nsec}")
    if not (0 <= sec < 2**31):
        raise _Error(0, f"{where}.sec: must be in [0, 2^31) (a time from the start), got {sec}")
    return (sec * 1_000_000_000 + nsec) / 1e9   # correctly rounded: 500 ns is 5e-07


def parse_joint_trajectory(text: str, source: str) -> JointTrajectoryData:
    """Read a ``JointTrajectory`` from YAML text: a ``FollowJointTrajectory`` goal, the
    message alone, or ``ros2 topic echo`` output (see the module docstring).

    Parameters
    ----------
    text : str
        The YAML document.
    source : str
        The file, named in every error.

    Returns
    -------
    JointTrajectoryData
        Its arrays, shape (n_points, n_joints), and joint names.

    Raises
    ------
    TrajectoryFileError
        YAML outside the subset read, unknown or mistyped fields, points without
        positions or velocities, lists of another length than ``joint_names``.
    """
    try:
        doc, comments = _parse_yaml(text)
        return _message(doc, comments)
    except _Error as exc:
        where = f"line {exc.line}: " if exc.line else ""
        raise TrajectoryFileError(f"{source}: {where}{exc.msg}") from None
    except RecursionError:
        raise TrajectoryFileError(f"{source}: collections nested too deeply") from None


def _message(doc: Any, comments: dict[str, str]) -> JointTrajectoryData:
    if isinstance(doc, dict) and "trajectory" in doc:
        goal = _table(doc, _GOAL_KEYS, "goal")
        multi = goal.get("multi_dof_trajectory")
        if isinstance(multi, dict) and multi.get("points"):
            raise _Error(0, "multi_dof_trajectory: a multi-DOF trajectory is not read (give joint "
                            "positions in trajectory.points)")
        msg, where = goal["trajectory"], "trajectory"
    else:
        msg, where = doc, "trajectory"
    msg = _table(msg, _TRAJECTORY_KEYS, where)
    if "header" in msg and msg["header"] is not None:
        header = _table(msg["header"], _HEADER_KEYS, f"{where}.header")
        if "stamp" in header:
            _duration(header["stamp"], f"{where}.header.stamp")
    names = msg.get("joint_names")
    if not isinstance(names, list) or not names or not all(isinstance(s, str) and s for s in names):
        raise _Error(0, f"{where}.joint_names: expected a list of joint names, got {_show(names)}")
    if len(set(names)) != len(names):
        raise _Error(0, f"{where}.joint_names: the names are not distinct: {_show(names)}")
    points = msg.get("points")
    if not isinstance(points, list) or not points:
        raise _Error(0, f"{where}.points: expected a non-empty list of points, got {_show(points)}")
    n = len(names)
    cols: dict[str, list[list[float]]] = {k: [] for k in _POINT_KEYS[:4]}
    t: list[float] = []
    for i, p in enumerate(points):
        pw = f"{where}.points[{i}]"
        p = _table(p, _POINT_KEYS, pw)
        if "time_from_start" not in p:
            raise _Error(0, f"{pw}.time_from_start: missing (required)")
        t.append(_duration(p["time_from_start"], f"{pw}.time_from_start"))
        for key in cols:
            values = _floats(p.get(key, []), f"{pw}.{key}")
            if values and len(values) != n:
                raise _Error(0, f"{pw}.{key}: {len(values)} values, expected {n} (one per joint "
                                f"of joint_names)")
            cols[key].append(values)
    arrays: dict[str, np.ndarray | None] = {}
    for key, rows in cols.items():
        given = [bool(r) for r in rows]
        if not any(given):
            arrays[key] = None
            continue
        if not all(given):
            i = given.index(False)
            raise _Error(0, f"{where}.points[{i}].{key}: empty, but other points have {key}")
        arrays[key] = np.asarray(rows, dtype=float)
    q, qd = arrays["positions"], arrays["velocities"]
    if q is None or qd is None:
        key = "positions" if q is None else "velocities"
        raise _Error(0, f"{where}.points: no {key} (preshape needs positions and velocities)")
    return JointTrajectoryData(np.asarray(t), q, qd, arrays["accelerations"], arrays["effort"],
                               list(names), comments)
