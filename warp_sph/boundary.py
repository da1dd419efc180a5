"""Prescribed-temperature (Dirichlet) particles, driven from a table sampled in time."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import warp as wp

from .equations.heat import apply_dirichlet

__all__ = ["DirichletTemperature"]


@dataclasses.dataclass
class DirichletTemperature:
    """Temperatures of some particles as a function of time, tabulated for the device.

    Args:
        particles: indices of the prescribed particles, shape [M].
        start, step: time of the first row [s] and the row spacing [s].
        table: temperatures [K], shape [K, M]; linearly interpolated in time.
    """

    particles: wp.array
    start: float
    step: float
    table: wp.array

    @classmethod
    def from_function(
        cls,
        function: Callable[[np.ndarray, np.ndarray], np.ndarray],
        particles: np.ndarray,
        positions: np.ndarray,
        end_time: float,
        step: float,
        device: str,
        start: float = 0.0,
    ) -> DirichletTemperature:
        """Tabulate ``function(t, positions) -> T [K]`` for t in [start, end_time] every ``step`` [s].

        ``positions`` (M, 3) [m] are those of the prescribed particles. The linear interpolation
        error is about step²/8 · |∂²T/∂t²|.
        """
        rows = max(int(np.ceil((end_time - start) / step)) + 2, 2)
        times = start + np.arange(rows) * step
        values = np.stack([np.asarray(function(t, positions), dtype=np.float64) for t in times])
        return cls(
            particles=wp.array(np.asarray(particles, dtype=np.int32), dtype=wp.int32, device=device),
            start=float(start),
            step=float(step),
            table=wp.array(values.astype(np.float32), dtype=wp.float32, device=device),
        )

    def apply(self, state) -> None:
        """Write the prescribed temperatures for the state's current time."""
        wp.launch(
            apply_dirichlet,
            dim=self.particles.shape[0],
            inputs=[state.time, wp.float64(self.start), wp.float64(self.step), self.table, self.particles],
            outputs=[state.temperature, state.temperature_carry],
            device=state.temperature.device,
        )
