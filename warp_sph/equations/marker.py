"""The free-surface marker (SPEC.md section 2; the seed's ref. 10).

    C_i = Σ_j (m_j/ρ_j) W_ij  (self term included),    ∇C_i = Σ_j (m_j/ρ_j) ∇_i W_ij

C ≈ 1 inside the particle cloud and falls towards 0.5 at a free surface. A particle with
C <= 0.95 is a surface particle (R_i = 1). ∇C points into the cloud (∇_i W_ij is along r_i - r_j
times dW/dr <= 0). Units: C dimensionless, ∇C [1/m].
"""

from __future__ import annotations

import warp as wp

from ..model import KernelParams
from ..neighbors import minimum_image
from ..smoothing import cubic_grad, cubic_w

__all__ = ["SURFACE_THRESHOLD", "surface_marker"]

SURFACE_THRESHOLD = 0.95


@wp.kernel
def surface_marker(
    kp: KernelParams,
    threshold: float,
    x: wp.array(dtype=wp.vec3),
    density: wp.array(dtype=wp.float32),
    mass: wp.array(dtype=wp.float32),
    nbr_count: wp.array(dtype=wp.int32),
    nbr_index: wp.array2d(dtype=wp.int32),
    color: wp.array(dtype=wp.float32),
    color_gradient: wp.array(dtype=wp.vec3),
    surface: wp.array(dtype=wp.int8),
):
    """Write C, ∇C and the surface flag of every particle."""
    i = wp.tid()
    xi = x[i]
    c = mass[i] / density[i] * cubic_w(0.0, kp.inv_h, kp.norm)
    g = wp.vec3(0.0, 0.0, 0.0)
    for k in range(nbr_count[i]):
        j = nbr_index[k, i]
        d = minimum_image(xi - x[j], kp.period)
        r = wp.length(d)
        if r < kp.support:
            v = mass[j] / density[j]
            c += v * cubic_w(r, kp.inv_h, kp.norm)
            g += v * cubic_grad(d, r, kp.inv_h, kp.norm)
    color[i] = c
    color_gradient[i] = g
    if c <= threshold:
        surface[i] = wp.int8(1)
    else:
        surface[i] = wp.int8(0)
