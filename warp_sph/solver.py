"""The time step of the seed's method (SPEC.md section 3), one launcher per term.

    neighbours → [melt: marker, pressure, forces, continuity] → heat rates → dt → integrate → clock

Every launcher reads the step size from the device clock, so a step never synchronises with the
host and a chunk of steps can be captured in a CUDA graph.
"""

from __future__ import annotations

import dataclasses

import warp as wp

from .boundary import DirichletTemperature
from .equations.heat import advance_temperature, conduction
from .equations.marker import SURFACE_THRESHOLD, surface_marker
from .model import Model
from .neighbors import NeighborList, default_max_neighbors
from .state import State
from .timestep import TimeStepFactors, TimeStepParams, advance_clock, finish_step, stable_step

__all__ = ["SolverOptions", "Solver"]


@dataclasses.dataclass(frozen=True)
class SolverOptions:
    """Numerical choices of a run (the physics lives in the model and the sources).

    Attributes:
        fixed_dt: a fixed step [s]; 0 selects the adaptive step of SPEC.md section 3.
        max_dt: upper bound of the adaptive step [s].
        factors: safety factors of the four stability criteria.
        max_neighbors: neighbour list width (None: twice the lattice count inside 2h).
        chunk: steps between host synchronisations in :meth:`Solver.advance`.
    """

    fixed_dt: float = 0.0
    max_dt: float = 1.0
    factors: TimeStepFactors = TimeStepFactors()
    max_neighbors: int | None = None
    chunk: int = 200


class Solver:
    """Advances a :class:`State` of a :class:`Model` in time.

    Args:
        model: the static data.
        options: numerical options.
        dirichlet: prescribed temperatures, if any.
        heat_sources: objects with ``add_heating(state, source_rate, loss_rate)`` adding a heating
            rate [W/kg] to ``source_rate`` (lasers) or a cooling rate to ``loss_rate`` (surface losses);
            the solver tallies both as energy in and out of every particle.
    """

    def __init__(
        self,
        model: Model,
        options: SolverOptions = SolverOptions(),
        dirichlet: DirichletTemperature | None = None,
        heat_sources=(),
    ):
        self.model = model
        self.options = options
        self.dirichlet = dirichlet
        self.heat_sources = list(heat_sources)
        device = model.device
        n = model.particle_count
        width = options.max_neighbors or default_max_neighbors(model.dim, model.h / model.dx)
        self.neighbors = NeighborList(
            n, model.support, model.bounds, period=model.period, max_neighbors=width, device=device
        )
        self.kernel = model.kernel_params()
        self.material = model.material.to_warp()
        self.heat_rate = wp.zeros(n, dtype=wp.float32, device=device)
        self.source_rate = wp.zeros(n, dtype=wp.float32, device=device)
        self.loss_rate = wp.zeros(n, dtype=wp.float32, device=device)
        self.dt_candidate = wp.full(1, 1.0e30, dtype=wp.float32, device=device)
        self.stop_time = wp.zeros(1, dtype=wp.float64, device=device)
        self.dt_params = self._time_step_params()
        self._neighbors_current = False

    def _time_step_params(self) -> TimeStepParams:
        f = self.options.factors
        p = TimeStepParams()
        p.acoustic, p.viscous, p.capillary, p.thermal = f.acoustic, f.viscous, f.capillary, f.thermal
        p.h = self.model.h
        p.sound_speed = 0.0
        p.viscosity = 0.0
        p.surface_tension = 0.0
        p.flow = 0
        return p

    def _launch(self, kernel, inputs, dim=None):
        wp.launch(kernel, dim=dim or self.model.particle_count, inputs=inputs, device=self.model.device)

    # --- the terms of one step -------------------------------------------------------------------

    def find_neighbors(self, state: State) -> None:
        """Neighbour lists and the free-surface marker; particles do not move in a conduction-only
        model, so both are computed once."""
        if not self._neighbors_current:
            nl = self.neighbors
            nl.build(state.position)
            self._launch(
                surface_marker,
                [self.kernel, SURFACE_THRESHOLD, state.position, state.density, self.model.mass, nl.count,
                 nl.index, state.color, state.color_gradient, state.surface],
            )
            self._neighbors_current = True

    def heat_rates(self, state: State) -> None:
        """q_i [W/kg]: conduction, then the sources' heating and losses."""
        nl = self.neighbors
        self._launch(
            conduction,
            [self.kernel, self.material, state.position, state.temperature, state.density,
             self.model.mass, nl.count, nl.index, self.heat_rate],
        )
        if self.heat_sources:
            self.source_rate.zero_()
            self.loss_rate.zero_()
            for source in self.heat_sources:
                source.add_heating(state, self.source_rate, self.loss_rate)

    def choose_dt(self, state: State) -> None:
        """dt on the device: fixed or the stability limit, clipped at the stop time."""
        m = self.model
        self._launch(
            stable_step,
            [self.dt_params, self.material, m.flags, state.phase, state.density, state.temperature,
             self.dt_candidate],
        )
        self._launch(
            finish_step,
            [self.dt_candidate, wp.float64(self.options.fixed_dt), wp.float64(self.options.max_dt),
             state.time, self.stop_time, state.dt],
            dim=1,
        )

    def integrate_heat(self, state: State) -> None:
        """Explicit temperature update of every particle, peak temperature and phase."""
        self._launch(
            advance_temperature,
            [self.material, self.model.flags, self.model.mass, self.heat_rate, self.source_rate, self.loss_rate,
             state.dt, state.temperature, state.temperature_carry, state.peak_temperature, state.phase,
             state.energy_in, state.energy_out],
        )

    def advance_clock(self, state: State) -> None:
        self._launch(advance_clock, [state.dt, self.stop_time, state.time, state.step], dim=1)
        if self.dirichlet is not None:
            self.dirichlet.apply(state)

    def step(self, state: State) -> None:
        """One step of SPEC.md section 3 (conduction-only model)."""
        self.find_neighbors(state)
        self.heat_rates(state)
        self.choose_dt(state)
        self.integrate_heat(state)
        self.advance_clock(state)

    # --- driving ---------------------------------------------------------------------------------

    def prepare(self, state: State) -> None:
        """Bring a fresh or restored state in line with the model (prescribed temperatures)."""
        if self.dirichlet is not None:
            self.dirichlet.apply(state)

    def advance(self, state: State, stop_time: float, progress=None) -> None:
        """Step until the state's time reaches ``stop_time`` [s].

        Steps run in chunks of ``options.chunk`` between host reads of the clock; ``progress``,
        if given, is called as ``progress(time, step)`` after each chunk.
        """
        self.stop_time.fill_(float(stop_time))
        self.prepare(state)
        while True:
            time, step = state.clock()
            if progress is not None:
                progress(time, step)
            if time >= stop_time:
                return
            for _ in range(self.options.chunk):
                self.step(state)

