"""Solid particles as a wall for the melt: Adami, Hu and Adams (2012), J. Comput. Phys. 231, 7057.

A particle that does not move (solid, or ``FLAG_FIXED``; ``equations.phase``) is given, from the
moving particles f around it, a pressure and a ghost velocity (their eqs. 22 and 27, wall at rest):

    p_w = (Σ_f p_f W_wf + g · Σ_f ρ_f r_wf W_wf) / Σ_f W_wf          [Pa]
    ũ_w = -Σ_f u_f W_wf / Σ_f W_wf                                   [m/s]

r_wf = r_w - r_f. The pressure holds the melt against gravity without a gap (hydrostatics to
second order); it is clipped at zero, since for wall particles above a free surface (a wall
sticking out of the melt) the hydrostatic extrapolation is a suction that pulls the melt up the
wall (as in Adami et al.'s free-surface cases). The ghost velocity, used only in the viscous term,
places the no-slip condition midway between the last melt and the first wall particle. A wall
particle without moving neighbours gets p = 0 and ũ = 0. For moving particles the ghost velocity is
the velocity itself, so that the viscous kernels read one array.
"""

from __future__ import annotations

import warp as wp

from ..flow import FlowParams
from ..model import KernelParams
from ..neighbors import Neighbors, PairKernel, minimum_image
from ..smoothing import cubic_w
from .phase import moves

__all__ = ["wall_pressure_velocity"]


@wp.struct
class _WallSum:
    weight: float
    pressure: float
    head: wp.vec3
    velocity: wp.vec3


@wp.func
def _wall_pair(kp: KernelParams, flags: wp.array(dtype=wp.int32), phase: wp.array(dtype=wp.int8),
               x: wp.array(dtype=wp.vec3), velocity: wp.array(dtype=wp.vec3), density: wp.array(dtype=wp.float32),
               pressure: wp.array(dtype=wp.float32), xi: wp.vec3, acc: _WallSum, j: int):
    """acc plus the W-weighted pressure, ρ r and velocity of particle j, if it moves."""
    out = acc
    if moves(flags[j], phase[j]):
        d = minimum_image(xi - x[j], kp.period)
        r = wp.length(d)
        if r < kp.support:
            w = cubic_w(r, kp.inv_h, kp.norm)
            out.weight = acc.weight + w
            out.pressure = acc.pressure + pressure[j] * w
            out.head = acc.head + density[j] * w * d
            out.velocity = acc.velocity + velocity[j] * w
    return out


def _make_wall_pressure_velocity(query: bool):
    @wp.kernel
    def wall_pressure_velocity(
        kp: KernelParams,
        fp: FlowParams,
        flags: wp.array(dtype=wp.int32),
        phase: wp.array(dtype=wp.int8),
        x: wp.array(dtype=wp.vec3),
        velocity: wp.array(dtype=wp.vec3),
        density: wp.array(dtype=wp.float32),
        nb: Neighbors,
        active: wp.array(dtype=wp.int8),
        pressure: wp.array(dtype=wp.float32),
        viscous_velocity: wp.array(dtype=wp.vec3),
    ):
        """Wall pressure [Pa] into ``pressure`` and the velocity [m/s] the viscous term sees into
        ``viscous_velocity`` (ghost velocity for walls, own velocity for moving particles), for every
        ``active`` particle (the others keep theirs: p = 0 and ũ = 0, no moving neighbour)."""
        i = wp.tid()
        if active[i] == wp.int8(0):
            return
        if moves(flags[i], phase[i]):
            viscous_velocity[i] = velocity[i]
            return
        xi = x[i]
        acc = _WallSum()
        acc.weight = wp.float32(0.0)
        acc.pressure = wp.float32(0.0)
        acc.head = wp.vec3(0.0, 0.0, 0.0)
        acc.velocity = wp.vec3(0.0, 0.0, 0.0)
        if wp.static(query):
            for j in wp.hash_grid_query(nb.grid, xi, nb.radius):
                if j != i:
                    acc = _wall_pair(kp, flags, phase, x, velocity, density, pressure, xi, acc, j)
        else:
            for k in range(nb.count[i]):
                acc = _wall_pair(kp, flags, phase, x, velocity, density, pressure, xi, acc, nb.index[k, i])
        if acc.weight > 0.0:
            pressure[i] = wp.max((acc.pressure + wp.dot(fp.gravity, acc.head)) / acc.weight, 0.0)
            viscous_velocity[i] = -acc.velocity / acc.weight
        else:
            pressure[i] = 0.0
            viscous_velocity[i] = wp.vec3(0.0, 0.0, 0.0)

    return wall_pressure_velocity


wall_pressure_velocity = PairKernel(_make_wall_pressure_velocity)
