"""What the soak scripts share (run as ``python benchmarks/<script>.py``)."""

from __future__ import annotations

from typing import Any

import numpy as np


class CorruptingPlantBase:
    """A plant wrapper that passes commands, time and truth through and keeps what a subclass's
    ``measure()`` needs to corrupt frames: the share ``rate``, the generator, the last frame and its
    time stamp, and the class of the frame delivered last (``kind``, "" when clean)."""

    def __init__(self, plant: Any, rate: float, rng: np.random.Generator) -> None:
        self.plant, self.rate, self.rng = plant, rate, rng
        self.kind = ""
        self.previous: Any = None
        self.last_t = 0.0

    def command(self, cmd: Any) -> None:
        self.plant.command(cmd)

    def advance(self, duration_s: float) -> None:
        self.plant.advance(duration_s)

    def truth(self) -> Any:
        return self.plant.truth()
