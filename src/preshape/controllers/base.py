"""The controller types, for annotations: which models a plant runs, which preshaping inverts;
the cap on a law's computation delay."""

from __future__ import annotations

from typing import TypeAlias

from .industrial import IndustrialController
from .linear import PD, PID, DDACascade, PositionServo, TransferFunction

#: The linear models: simulated by the plants and inverted by preshaping.
LinearController: TypeAlias = PD | PositionServo | PID | DDACascade | TransferFunction

#: Any controller model a simulated plant runs: the linear ones and the black-box
#: :class:`~preshape.controllers.industrial.IndustrialController`.
Controller: TypeAlias = PD | PositionServo | PID | DDACascade | TransferFunction | IndustrialController

#: Most samples of computation delay a controller model is given (``preshape(...,
#: delay=)``) or a simulated plant runs (``Unmodeled.delay``; a scenario's fields).
MAX_DELAY = 1000
#: Longest drive current-loop lag a controller model is given (``preshape(...,
#: current_lag=)``), s.
MAX_CURRENT_LAG = 1.0
#: Longest transport delay of a robot interface a reference is sent ahead of
#: (``preshape(..., transport_delay=)``), s.
MAX_TRANSPORT_DELAY = 1.0

__all__ = ["Controller", "LinearController", "MAX_CURRENT_LAG", "MAX_DELAY", "MAX_TRANSPORT_DELAY"]
