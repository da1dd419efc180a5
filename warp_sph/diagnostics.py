"""Whole-system figures read at output time: the energy audit.

    E_particles = Σ_i m_i h(T_i) + ½ m_i |u_i|²        [J]

with h the specific enthalpy of the apparent heat capacity (``materials.enthalpy64``). Without
prescribed temperatures, E_particles - E_particles(0) must equal the energy the sources put in
minus what the surface lost (both tallied per particle by the temperature update).
"""

from __future__ import annotations

import numpy as np
import warp as wp

from .materials import MaterialParams, enthalpy64
from .model import FLAG_DIRICHLET

__all__ = ["energy_audit", "energy_totals"]


@wp.kernel
def _particle_energies(
    mat: MaterialParams,
    flags: wp.array(dtype=wp.int32),
    mass: wp.array(dtype=wp.float32),
    temperature: wp.array(dtype=wp.float32),
    carry: wp.array(dtype=wp.float32),
    velocity: wp.array(dtype=wp.vec3),
    enthalpy: wp.array(dtype=wp.float64),
    kinetic: wp.array(dtype=wp.float64),
):
    i = wp.tid()
    if (flags[i] & FLAG_DIRICHLET) != 0:
        enthalpy[i] = wp.float64(0.0)
        kinetic[i] = wp.float64(0.0)
        return
    m = wp.float64(mass[i])
    exact = wp.float64(temperature[i]) - wp.float64(carry[i])
    enthalpy[i] = m * enthalpy64(mat, exact)
    u = velocity[i]
    kinetic[i] = wp.float64(0.5) * m * wp.float64(wp.dot(u, u))


def energy_totals(model, state) -> dict[str, float]:
    """Enthalpy, kinetic energy, energy deposited and lost so far [J] (host floats; syncs)."""
    n = model.particle_count
    enthalpy = wp.zeros(n, dtype=wp.float64, device=model.device)
    kinetic = wp.zeros(n, dtype=wp.float64, device=model.device)
    wp.launch(
        _particle_energies,
        dim=n,
        inputs=[model.material.to_warp(), model.flags, model.mass, state.temperature, state.temperature_carry,
                state.velocity],
        outputs=[enthalpy, kinetic],
        device=model.device,
    )
    return {
        "enthalpy_J": float(np.sum(enthalpy.numpy())),
        "kinetic_J": float(np.sum(kinetic.numpy())),
        "deposited_J": float(np.sum(state.energy_in.numpy())),
        "lost_J": float(np.sum(state.energy_out.numpy())),
    }


def energy_audit(initial: dict, now: dict) -> dict[str, float]:
    """The balance between two ``energy_totals``: change of particle energy against sources - losses.

    ``residual_rel`` is the imbalance relative to the energy deposited (or to the change, if larger).
    """
    change = (now["enthalpy_J"] + now["kinetic_J"]) - (initial["enthalpy_J"] + initial["kinetic_J"])
    net = (now["deposited_J"] - initial["deposited_J"]) - (now["lost_J"] - initial["lost_J"])
    scale = max(abs(now["deposited_J"] - initial["deposited_J"]), abs(change), 1e-300)
    return {
        "deposited_J": now["deposited_J"] - initial["deposited_J"],
        "lost_J": now["lost_J"] - initial["lost_J"],
        "particle_energy_change_J": change,
        "kinetic_J": now["kinetic_J"],
        "residual_J": change - net,
        "residual_rel": (change - net) / scale,
    }
