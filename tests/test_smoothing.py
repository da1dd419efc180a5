"""The cubic spline kernel: normalisation, zero gradient sums, device functions equal to NumPy."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp
from scipy import integrate

from warp_sph.smoothing import (
    cubic_dwdr,
    cubic_dwdr_numpy,
    cubic_w,
    cubic_w_numpy,
    kernel_normalisation,
    laplacian_lattice_moment,
)


def lattice_offsets(dim, h_over_dx):
    n = int(np.ceil(2 * h_over_dx)) + 1
    g = np.arange(-n, n + 1, dtype=np.float64)
    return np.stack(np.meshgrid(*([g] * dim), indexing="ij"), axis=-1).reshape(-1, dim)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_continuous_normalisation(dim):
    # ∫ W dV = 1 exactly: 1D 2∫W dr, 2D 2π∫W r dr, 3D 4π∫W r² dr, quadrature to 1e-10
    h = 0.7
    measure = {1: lambda r: 2.0, 2: lambda r: 2 * np.pi * r, 3: lambda r: 4 * np.pi * r * r}[dim]
    value, _ = integrate.quad(lambda r: cubic_w_numpy(r, h, dim) * measure(r), 0, 2 * h, points=[h], epsabs=1e-13)
    assert value == pytest.approx(1.0, abs=1e-10)


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("h_over_dx", [1.2, 1.5, 2.0])
def test_lattice_partition_of_unity_and_zero_gradient(dim, h_over_dx):
    # On a simple lattice Σ V W = 1 up to the kernel's lattice error (below 2.5 % at h/dx >= 1.2,
    # measured), and Σ V ∇W = 0 by the lattice's point symmetry, to round-off.
    dx = 1.0
    h = h_over_dx * dx
    offsets = lattice_offsets(dim, h_over_dx) * dx
    r = np.linalg.norm(offsets, axis=1)
    volume = dx**dim
    assert np.sum(volume * cubic_w_numpy(r, h, dim)) == pytest.approx(1.0, abs=0.025)
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where(r[:, None] > 0, offsets / r[:, None], 0.0)
    gradient = np.sum(volume * cubic_dwdr_numpy(r, h, dim)[:, None] * unit, axis=0)
    assert np.abs(gradient).max() < 1e-12


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_first_moment_gives_gradient_of_linear_field(dim):
    # Σ V (x_j - x_i) ⊗ ∇_i W_ij = I within the lattice error (1.3 % at h = 1.5 dx): the SPH
    # gradient Σ V (f_j - f_i) ∇_i W_ij of a linear field is exact up to that error
    h = 1.5
    offsets = lattice_offsets(dim, h)
    r = np.linalg.norm(offsets, axis=1)
    keep = r > 0
    grad = cubic_dwdr_numpy(r[keep], h, dim)[:, None] * (-offsets[keep]) / r[keep, None]
    moment = (offsets[keep][:, :, None] * grad[:, None, :]).sum(axis=0)
    assert np.allclose(moment, np.eye(dim), atol=0.02)


def test_laplacian_lattice_moment_matches_direct_sum():
    # the 1D value at h = 1.5 dx, summed by hand: M = -Σ r³ W'(r) / (r² + η²)
    h, eta2 = 1.5, (0.15) ** 2
    r = np.array([1.0, 2.0])
    direct = -2 * np.sum(r**3 * cubic_dwdr_numpy(r, h, 1) / (r**2 + eta2))
    assert laplacian_lattice_moment(1, 1.5) == pytest.approx(direct, rel=1e-12)
    assert 0.95 < laplacian_lattice_moment(1, 1.5) < 0.99


@wp.kernel
def _evaluate(r: wp.array(dtype=float), inv_h: float, norm: float, w: wp.array(dtype=float), dw: wp.array(dtype=float)):
    i = wp.tid()
    w[i] = cubic_w(r[i], inv_h, norm)
    dw[i] = cubic_dwdr(r[i], inv_h, norm)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_device_kernel_equals_numpy(device, dim):
    h = 2.5e-6
    r = np.linspace(0, 2.2 * h, 301)
    rw = wp.array(r.astype(np.float32), dtype=float)
    w = wp.zeros(r.size, dtype=float)
    dw = wp.zeros(r.size, dtype=float)
    wp.launch(_evaluate, dim=r.size, inputs=[rw, 1.0 / h, kernel_normalisation(dim, h)], outputs=[w, dw])
    ref_w = cubic_w_numpy(r.astype(np.float32), h, dim)
    ref_dw = cubic_dwdr_numpy(r.astype(np.float32), h, dim)
    assert np.allclose(w.numpy(), ref_w, rtol=1e-5, atol=1e-6 * ref_w.max())
    assert np.allclose(dw.numpy(), ref_dw, rtol=1e-5, atol=1e-6 * np.abs(ref_dw).max())
    assert w.numpy()[-20:].max() == 0.0  # compact support: zero beyond 2h
