"""Short soft-contact relaxation of a settled bed under gravity.

Spheres of uniform density move under gravity (-z) and linear spring-dashpot normal contacts
(frictionless) with each other, the substrate z = 0 and, without periodicity, the side walls:

    m_i dv_i/dt = -m_i g e_z + sum_j F_ij - gamma m_i v_i,
    F_ij = max(0, k delta_ij - c_ij v_n,ij) n_ij,   delta_ij = r_i + r_j - |x_i - x_j|,
    c_ij = 2 sqrt(k m_ij) (critical damping),  m_ij = m_i m_j / (m_i + m_j).

Units inside: the mean diameter d, the mass m of a sphere of that diameter, the time sqrt(d / g). The
stiffness is set by the overlap a sphere of mass m takes on one contact, ``overlap_scale`` d
(k = m g / (overlap_scale d)); a sphere under a column of n spheres on three supports overlaps about
n overlap_scale / 3 d. The drag gamma (default 20 sqrt(g / d)) makes the motion overdamped, so that the
pile takes its weight without impacts. Semi-implicit Euler, dt = 0.1 sqrt(m_min / 2k).

Purpose and limit: it removes any residual overlap and loads the contacts; it is short on purpose. A
frictionless pile is not a static packing (the oblique pushes of the spheres above make supports roll),
so a long relaxation would slowly compact the loose rain-and-settle structure, which real powders keep
through friction. The default 400 steps move spheres by a small fraction of a diameter. At the end,
spheres that sank into the substrate or a wall (by about overlap_scale d) are put back onto it.
"""

from __future__ import annotations

import numpy as np

from .metrics import contact_pairs

__all__ = ["relax"]


def relax(centers, radii, box, periodic: bool = True, steps: int = 400, overlap_scale: float = 3e-5,
          drag: float = 20.0) -> np.ndarray:
    """Relax a packing; returns the new centres (M, 3) [m].

    centers (M, 3) [m], radii (M,) [m], box (Lx, Ly) [m]; steps of dt = 0.1 sqrt(m_min / 2k);
    overlap_scale: static overlap per unit weight on one contact [diameters]; drag: gamma [sqrt(g / d)].
    """
    if steps < 0:
        raise ValueError(f"relax: steps = {steps} must be >= 0")
    if not 0.0 < overlap_scale < 0.01:
        raise ValueError(f"relax: overlap_scale = {overlap_scale!r} must lie in (0, 0.01)")
    radii_m = np.asarray(radii, dtype=np.float64)
    m = len(radii_m)
    if m == 0 or steps == 0:
        return np.array(centers, dtype=np.float64).reshape(-1, 3)
    length = 2.0 * float(radii_m.mean())
    x = np.array(centers, dtype=np.float64).reshape(-1, 3) / length
    r = radii_m / length
    lx, ly = box[0] / length, box[1] / length
    mass = (2.0 * r) ** 3
    k = 1.0 / overlap_scale
    dt = 0.1 * np.sqrt(mass.min() / (2.0 * k))
    v = np.zeros_like(x)
    skin = 0.05
    planes = [(2, 1.0, 0.0)]
    if not periodic:
        planes += [(0, 1.0, 0.0), (0, -1.0, -lx), (1, 1.0, 0.0), (1, -1.0, -ly)]
    x_built = None
    for _ in range(steps):
        if x_built is None or np.max(np.abs(x - x_built)) > 0.25 * skin:
            # Between rebuilds the pairs, their periodic shifts and constants stay fixed.
            if periodic:
                x[:, 0] = np.mod(x[:, 0], lx)
                x[:, 1] = np.mod(x[:, 1], ly)
            i, j, _gap = contact_pairs(x, r, (lx, ly), periodic, tolerance=skin)
            shift = np.zeros((len(i), 3))
            if periodic:
                shift[:, 0] = -lx * np.round((x[i, 0] - x[j, 0]) / lx)
                shift[:, 1] = -ly * np.round((x[i, 1] - x[j, 1]) / ly)
            reach = r[i] + r[j]
            damping = 2.0 * np.sqrt(k * mass[i] * mass[j] / (mass[i] + mass[j]))
            owners = np.concatenate([i, j])
            x_built = x.copy()
        force = np.zeros_like(x)
        force[:, 2] -= mass
        if len(i):
            delta = x[i] - x[j] + shift
            dist = np.sqrt(np.einsum("ij,ij->i", delta, delta))
            n = delta / dist[:, None]
            overlap = reach - dist
            v_n = np.einsum("ij,ij->i", v[i] - v[j], n)
            f = np.where(overlap > 0.0, np.maximum(k * overlap - damping * v_n, 0.0), 0.0)
            fn = f[:, None] * n
            for axis in range(3):
                force[:, axis] += np.bincount(owners, weights=np.concatenate([fn[:, axis], -fn[:, axis]]),
                                              minlength=m)
        for axis, sign, offset in planes:
            overlap = r - (sign * x[:, axis] - offset)
            hit = overlap > 0.0
            if np.any(hit):
                v_n = sign * v[hit, axis]
                f = np.maximum(k * overlap[hit] - 2.0 * np.sqrt(k * mass[hit]) * v_n, 0.0)
                force[hit, axis] += sign * f
        v += dt * (force / mass[:, None] - drag * v)
        x += dt * v
    if periodic:
        x[:, 0] = np.mod(x[:, 0], lx)
        x[:, 1] = np.mod(x[:, 1], ly)
        x[x[:, 0] >= lx, 0] = 0.0
        x[x[:, 1] >= ly, 1] = 0.0
    # The soft substrate and walls let spheres sink in by ~overlap_scale; put them back on the planes.
    x[:, 2] = np.maximum(x[:, 2], r)
    if not periodic:
        x[:, 0] = np.clip(x[:, 0], r, lx - r)
        x[:, 1] = np.clip(x[:, 1], r, ly - r)
    return x * length
