"""Leapfrog for the melt (SPEC.md section 3), knowing no physics: it takes the accelerations and the
density rates of the current positions and the device step dt.

    u^{n+1/2} = u^{n-1/2} + dt a^n,    r^{n+1} = r^n + dt u^{n+1/2},    ρ^{n+1} = ρ^n + dt (dρ/dt)^n

The staggered (kick then drift) form: the stored velocity is the half-step one, one force
evaluation per step, symplectic and second order for the pressure forces, and pairwise
antisymmetric forces change the total momentum only by round-off. Positions and densities are
summed with Kahan compensation: near rest a step's displacement (u dt ≈ 1e-12 m at 1e-4 m/s and
dt = 2e-8 s) is below the float32 spacing of a coordinate of 1e-4 m (7e-12 m) and would otherwise
round away, freezing a creeping drop. Particles that do not move are skipped; ``moved`` records,
in its element 0, whether any displacement exceeded half the neighbour skin.
"""

from __future__ import annotations

import warp as wp

from .equations.phase import moves

__all__ = ["leapfrog"]


@wp.kernel
def leapfrog(
    flags: wp.array(dtype=wp.int32),
    phase: wp.array(dtype=wp.int8),
    acceleration: wp.array(dtype=wp.vec3),
    density_rate: wp.array(dtype=wp.float32),
    dt: wp.array(dtype=wp.float64),
    half_skin: float,
    velocity: wp.array(dtype=wp.vec3),
    position: wp.array(dtype=wp.vec3),
    position_carry: wp.array(dtype=wp.vec3),
    density: wp.array(dtype=wp.float32),
    density_carry: wp.array(dtype=wp.float32),
    moved: wp.array(dtype=wp.int32),
):
    """Kick, drift and compress every moving particle by the step ``dt[0]`` [s]."""
    i = wp.tid()
    if not moves(flags[i], phase[i]):
        return
    h = float(dt[0])
    u = velocity[i] + h * acceleration[i]
    velocity[i] = u
    step = h * u
    if wp.length(step) > half_skin:
        wp.atomic_max(moved, 0, 1)
    x = position[i]
    y = step - position_carry[i]
    x_new = x + y
    position_carry[i] = (x_new - x) - y
    position[i] = x_new
    rho = density[i]
    z = h * density_rate[i] - density_carry[i]
    rho_new = rho + z
    density_carry[i] = (rho_new - rho) - z
    density[i] = rho_new
