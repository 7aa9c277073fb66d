"""What preshape ships, by name: robot models, scenarios and the documentation.

* models: ``builtin:NAME`` as a robot ``file`` or ``model`` in a scenario, the files
  ``preshape/data/NAME.xml`` (MJCF) and ``NAME.urdf`` (:func:`model_path`);
* scenarios: ``builtin:NAME`` in place of a scenario file (``preshape plan builtin:dda``),
  the repository's ``examples/scenarios/NAME.toml`` (:func:`scenario_path`);
* documentation: ``preshape help TOPIC`` prints the repository's ``docs/TOPIC.md``
  (:func:`help_text`).

The wheel carries copies of the scenarios and the docs under ``preshape/data/``
(``setup.py`` copies them at build time, so that each has one home in the repository); an
editable install reads them from its checkout. ``preshape list`` prints
:func:`listing`. A name that does not exist is a
:class:`~preshape.exceptions.ScenarioError` (or :class:`~preshape.exceptions.InputError`
for a help topic) naming the nearest shipped name and every one.
"""

from __future__ import annotations

import difflib
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..exceptions import InputError, ScenarioError

__all__ = ["PREFIX", "BuiltinScenario", "data_dir", "help_text", "help_topics", "is_builtin",
           "listing", "model_names", "model_path", "scenario_path", "scenarios"]

#: Prefix of a shipped model's or scenario's name.
PREFIX = "builtin:"
#: Model file extensions and what they are.
MODEL_KINDS = {".xml": "MJCF", ".urdf": "URDF"}
_PACKAGE = Path(__file__).resolve().parents[1]


def data_dir() -> Path:
    """The package's data folder, ``preshape/data`` (models; in a wheel also ``scenarios/``
    and ``docs/``)."""
    return _PACKAGE / "data"


def _shipped(folder: str, checkout: str) -> Path:
    """``preshape/data/folder`` in a wheel, the checkout's ``checkout`` folder in an
    editable install (where ``setup.py`` copies nothing)."""
    own = data_dir() / folder
    if own.is_dir():
        return own
    root = _PACKAGE.parents[1]          # src/preshape -> the repository
    repo = root / checkout
    if (root / "pyproject.toml").is_file() and repo.is_dir():
        return repo
    return own                          # missing: the callers say what is not there


def is_builtin(name: str | os.PathLike[str]) -> bool:
    """Whether ``name`` is a ``builtin:NAME`` (not a file path).

    Parameters
    ----------
    name : str or path-like
        A scenario argument or a robot file field.

    Returns
    -------
    bool
    """
    return isinstance(name, str) and name.startswith(PREFIX)


def _unknown(what: str, name: str, known: list[str]) -> str:
    near = difflib.get_close_matches(name, known, n=1)
    hint = f"; did you mean {PREFIX}{near[0]}?" if near else ""
    listed = ", ".join(PREFIX + k for k in known) or "none (the package data is missing)"
    return f"no shipped {what} '{PREFIX}{name}'; expected one of {listed}{hint} (preshape list)"


def model_names() -> list[str]:
    """Names of the shipped robot models (``builtin:NAME``), sorted."""
    return sorted({p.stem for ext in MODEL_KINDS for p in data_dir().glob(f"*{ext}")})


def model_path(name: str, ext: str) -> Path:
    """The file of a shipped model.

    Parameters
    ----------
    name : str
        ``builtin:NAME`` or ``NAME``.
    ext : str
        ``".xml"`` (MJCF) or ``".urdf"``.

    Returns
    -------
    Path
        ``preshape/data/NAME`` + ``ext``.

    Raises
    ------
    ScenarioError
        No such model with that extension; the message lists the shipped ones.
    """
    stem = name.removeprefix(PREFIX)
    file = data_dir() / (stem + ext)
    if not file.is_file():
        known = sorted(p.stem for p in data_dir().glob(f"*{ext}"))
        raise ScenarioError(_unknown("model", stem, known))   # of this kind (preshape list: kinds)
    return file


@dataclass(frozen=True)
class BuiltinScenario:
    """A shipped scenario.

    Attributes
    ----------
    name : str
        Its name (``builtin:`` + ``name`` addresses it).
    path : Path
        Its TOML file.
    description : str
        Its ``description`` field (else its ``name``).
    extras : tuple of str
        Optional extras it needs (``mujoco``, ``pinocchio``).
    """

    name: str
    path: Path
    description: str
    extras: tuple[str, ...]


def _scenario_dir() -> Path:
    return _shipped("scenarios", "examples/scenarios")


def scenarios() -> list[BuiltinScenario]:
    """The shipped scenarios, sorted by name (each file is read, not validated)."""
    out = []
    for p in sorted(_scenario_dir().glob("*.toml")):
        try:
            raw = tomllib.loads(p.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
            raw = {}
        robot, plant = (t if isinstance(t := raw.get(k), dict) else {} for k in ("robot", "plant"))
        extras = []
        if robot.get("type") == "mjcf_planar" or plant.get("type") == "mujoco":
            extras.append("mujoco")
        if robot.get("type") in ("urdf", "mjcf"):
            extras.append("pinocchio")
        text = raw.get("description") or raw.get("name") or p.stem
        out.append(BuiltinScenario(p.stem, p, " ".join(str(text).split()), tuple(extras)))
    return out


def scenario_path(name: str | os.PathLike[str]) -> Path:
    """A scenario argument as a file: ``builtin:NAME`` is a shipped scenario, anything else
    a path (returned as is; reading it reports a missing file).

    Parameters
    ----------
    name : str or path-like
        ``builtin:NAME`` or a TOML file.

    Returns
    -------
    Path

    Raises
    ------
    ScenarioError
        ``builtin:NAME`` is not shipped; the message lists the shipped scenarios.
    """
    if not is_builtin(name):
        return Path(name)
    stem = str(name).removeprefix(PREFIX)
    file = _scenario_dir() / f"{stem}.toml"
    if not file.is_file():
        raise ScenarioError(_unknown("scenario", stem, [s.name for s in scenarios()]))
    return file


def help_topics() -> dict[str, Path]:
    """``preshape help`` topics: name -> Markdown file (``scenario``, ``robots``, ...)."""
    return {p.stem: p for p in sorted(_shipped("docs", "docs").glob("*.md"))}


def help_text(topic: str) -> str:
    """The text of a documentation topic (Markdown).

    Parameters
    ----------
    topic : str
        A name of :func:`help_topics`, e.g. ``"scenario"`` (the scenario file format).

    Returns
    -------
    str

    Raises
    ------
    InputError
        Unknown topic; the message lists the topics.
    """
    topics = help_topics()
    if topic not in topics:
        near = difflib.get_close_matches(topic, list(topics), n=1)
        hint = f"did you mean {near[0]}? " if near else ""
        raise InputError(f"no help topic {topic!r}; {hint}topics: "
                         f"{', '.join(topics) or 'none (the package data is missing)'}")
    return topics[topic].read_text(encoding="utf-8")


def listing() -> str:
    """What ``preshape list`` prints: the shipped scenarios and models, with what they need."""
    rows = scenarios()
    width = max([len(PREFIX + s.name) for s in rows] + [len(PREFIX + m) for m in model_names()] + [8])
    lines = ["Scenarios (in place of a scenario file: preshape plan builtin:NAME --out plan.csv;",
             "preshape list NAME prints one, to start your own from):"]
    for s in rows:
        need = f"  [needs preshape[{','.join(s.extras)}]]" if s.extras else ""
        lines.append(f"  {PREFIX + s.name:<{width}}  {s.description}{need}")
    lines += ["", "Robot models (in a scenario: [robot] file = \"builtin:NAME\", or model = ...):"]
    for m in model_names():
        kinds = [f"{m}{ext} ({kind})" for ext, kind in MODEL_KINDS.items()
                 if (data_dir() / (m + ext)).is_file()]
        lines.append(f"  {PREFIX + m:<{width}}  {', '.join(kinds)}")
    lines += ["", "Documentation: preshape help TOPIC, topics: " + ", ".join(help_topics())]
    return "\n".join(lines)
