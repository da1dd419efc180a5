"""The weakly compressible equation of state (SPEC.md section 1).

    p_i = c_z² (ρ_i - ρ0(T_i)),    ρ0(T) = ρ0 (1 - α_T (T - T_ref))

p [Pa], c_z the numerical sound speed [m/s], ρ [kg/m³]; the rest density follows the temperature
with the volumetric expansion α_T [1/K] (``materials.rest_density``; the seed's printed form
ρ0 (1 + α_T (1 - T/T0)) is not dimensionless, SPEC.md). A linear law rather than Tait's: the
seed's, and with Mach numbers below 0.1 the two differ by O(δρ/ρ)² < 1e-4. Only moving
particles are given a pressure here; walls get theirs from ``equations.wall``.
"""

from __future__ import annotations

import warp as wp

from ..flow import FlowParams
from ..materials import MaterialParams, rest_density
from .phase import moves

__all__ = ["equation_of_state", "linear_pressure"]


@wp.func
def linear_pressure(sound_speed2: float, density: float, rest: float):
    """c_z² (ρ - ρ0) [Pa] for c_z² [m²/s²] and densities [kg/m³]."""
    return sound_speed2 * (density - rest)


@wp.kernel
def equation_of_state(
    fp: FlowParams,
    mat: MaterialParams,
    flags: wp.array(dtype=wp.int32),
    phase: wp.array(dtype=wp.int8),
    density: wp.array(dtype=wp.float32),
    temperature: wp.array(dtype=wp.float32),
    pressure: wp.array(dtype=wp.float32),
):
    """Write the pressure [Pa] of every moving particle."""
    i = wp.tid()
    if moves(flags[i], phase[i]):
        pressure[i] = linear_pressure(fp.sound_speed2, density[i], rest_density(mat, temperature[i]))
