"""Events: what the run log should say about the controllers' decisions."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass
class Event:
    """A mode change, a refused command, a warning or a fault."""

    t_s: float
    """Controller time [s]."""
    kind: str
    """'mode', 'refused', 'info' (a controller's progress), 'warning', 'fault', or
    'contact' (the simulator's: a body part or a tunnel touched, for evaluation)."""
    message: str
    """One line for a person."""
    data: dict[str, Any] = field(default_factory=dict)
    """Details for a program."""
