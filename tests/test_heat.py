"""Heat conduction and phase change against mathematics: erfc conduction, energy conservation,
the apparent heat capacity's integral, prescribed temperatures and the device clock."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp
from scipy.special import erfc

from warp_sph import (
    FLAG_DIRICHLET,
    FLAG_FIXED,
    ConductivityProfile,
    DirichletTemperature,
    LatentProfile,
    Material,
    Model,
    Solver,
    SolverOptions,
    State,
    lattice,
)
from warp_sph.materials import MaterialParams, conductivity, heat_capacity, specific_enthalpy

STEEL_LIKE = {"rest_density": 7200.0, "cp_solid": 711.6, "cp_liquid": 837.2, "latent_heat": 2.7e5, "solidus": 1679.0,
              "liquidus": 1727.0, "chi_solid": 19.3, "chi_liquid": 135.1}


def erfc_solution(t, x, t_wall=400.0, t_cold=300.0, diffusivity=1.0):
    return t_cold + (t_wall - t_cold) * erfc(x / (2.0 * np.sqrt(diffusivity * t)))


def rod_error(dx, device, t0=0.05, t1=0.15, length=3.0):
    """Max |T - T_exact| on x in [0, 1] after conducting from t0 to t1 (exact start, exact ghosts)."""
    material = Material(rest_density=1.0, cp_solid=1.0, cp_liquid=1.0, latent_heat=0.0, solidus=1e4,
                        liquidus=1e4 + 1.0, chi_solid=1.0, chi_liquid=1.0)
    ghost = 3
    positions = lattice(1, [int(round(length / dx)) + ghost, 1, 1], dx, origin=(-ghost * dx, 0, 0))
    x = positions[:, 0]
    flags = np.where(x < 0, FLAG_FIXED | FLAG_DIRICHLET, FLAG_FIXED)
    model = Model.build(dim=1, dx=dx, h_over_dx=1.5, material=material, positions=positions,
                        mass=np.full(x.size, dx), flags=flags, device=device)
    state = State.from_numpy(device, position=positions, density=np.ones(x.size), temperature=erfc_solution(t0, x),
                             time=t0)
    ghosts = np.nonzero(x < 0)[0]
    dirichlet = DirichletTemperature.from_function(lambda t, p: erfc_solution(t, p[:, 0]), ghosts,
                                                   positions[ghosts], t1, 1e-4, device, start=t0)
    dt = 0.1 * dx * dx  # the thermal limit is 0.125 ρ Cp h²/χ = 0.28 dx²: dt ∝ dx² keeps O(dt) = O(dx²)
    solver = Solver(model, SolverOptions(fixed_dt=dt), dirichlet=dirichlet)
    solver.advance(state, t1)
    out = state.to_numpy()
    assert out["time"] == t1
    keep = (x >= 0) & (x <= 1.0)
    return np.abs(out["temperature"][keep] - erfc_solution(t1, x[keep])).max()


def test_erfc_conduction_converges_at_second_order(device):
    # T = T_c + (T_w - T_c) erfc(x / 2√(αt)): the operator is second order in space and the explicit
    # step, with dt ∝ dx², adds O(dx²): halving dx must divide the error by about 4 (order >= 1.7).
    errors = [rod_error(dx, device) for dx in (0.04, 0.02)]
    order = np.log2(errors[0] / errors[1])
    assert errors[1] < 0.02  # K, on a 100 K step
    assert order > 1.7, (errors, order)


def block(device, profile=LatentProfile.UNIFORM, temperatures=None, n=10, dim=3):
    material = Material(**STEEL_LIKE, latent_profile=profile)
    dx = 1e-5
    positions = lattice(dim, [n, n, n], dx)
    rng = np.random.default_rng(4)
    temperature = rng.uniform(300.0, 2200.0, len(positions)) if temperatures is None else temperatures
    model = Model.build(dim=dim, dx=dx, h_over_dx=1.5, material=material, positions=positions,
                        mass=np.full(len(positions), material.rest_density * dx**dim),
                        flags=np.full(len(positions), FLAG_FIXED), device=device)
    state = State.from_numpy(device, position=positions, density=np.full(len(positions), material.rest_density),
                             temperature=temperature)
    return model, state


def solid_energy(model, state):
    """Σ m Cp_S T [J] on the host in float64, T corrected by its compensated-sum remainder."""
    t = state.temperature.numpy().astype(np.float64) - state.temperature_carry.numpy()
    return float(np.sum(model.mass.numpy().astype(np.float64) * model.material.cp_solid * t))


def test_insulated_solid_block_conserves_energy(device):
    # all solid, constant Cp: d/dt Σ m Cp T = Σ_i Σ_j (antisymmetric pair terms) = 0 exactly;
    # the drift allowed is float32 round-off of the rates, ~1e-7 relative per step.
    model, state = block(device, temperatures=np.random.default_rng(5).uniform(300.0, 1500.0, 1000))
    before = solid_energy(model, state)
    spread = state.temperature.numpy().std()
    solver = Solver(model, SolverOptions())
    solver.advance(state, 4e-4)
    after = solid_energy(model, state)
    steps = state.clock()[1]
    assert steps > 20
    assert state.temperature.numpy().std() < 0.8 * spread  # heat did flow
    assert abs(after - before) / before < 1e-6


@wp.kernel
def _material_curves(
    mat: MaterialParams, t: wp.array(dtype=float), cp: wp.array(dtype=float), h: wp.array(dtype=float),
    chi: wp.array(dtype=float),
):
    i = wp.tid()
    cp[i] = heat_capacity(mat, t[i])
    h[i] = specific_enthalpy(mat, t[i])
    chi[i] = conductivity(mat, t[i])


@pytest.mark.parametrize("profile", [LatentProfile.UNIFORM, LatentProfile.PARABOLIC])
def test_heat_capacity_integrates_to_enthalpy_and_latent_heat(device, profile):
    material = Material(**STEEL_LIKE, latent_profile=profile)
    t = np.linspace(1500.0, 1900.0, 40001)
    ta = wp.array(t.astype(np.float32), dtype=float)
    cp = wp.zeros(t.size, dtype=float)
    h = wp.zeros(t.size, dtype=float)
    chi = wp.zeros(t.size, dtype=float)
    wp.launch(_material_curves, dim=t.size, inputs=[material.to_warp(), ta], outputs=[cp, h, chi])
    cp, h = cp.numpy().astype(np.float64), h.numpy().astype(np.float64)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (cp[1:] + cp[:-1]) * np.diff(t))])
    # ∫ Cp dT = h(T) - h(T_a) up to the trapezoid's error at the band edges, where the uniform
    # profile's Cp jumps by ΔH/(T_L - T_S): at most that jump times the 0.01 K spacing in all
    spacing = t[1] - t[0]
    edge_error = material.latent_heat / (material.liquidus - material.solidus) * spacing
    assert np.allclose(integral, h - h[0], rtol=0, atol=edge_error + 1e-6 * h[-1])
    # and h holds exactly ΔH more than the sensible heat across the band
    sensible = material.cp_solid * (1679.0 - 1500.0) + 0.5 * (711.6 + 837.2) * 48.0 + material.cp_liquid * 173.0
    assert (h[-1] - h[0]) - sensible == pytest.approx(material.latent_heat, rel=2e-5)


def conductivities(material, temperatures):
    t = wp.array(np.asarray(temperatures, dtype=np.float32), dtype=float, device="cpu")
    out = [wp.zeros(len(temperatures), dtype=float, device="cpu") for _ in range(3)]
    wp.launch(_material_curves, dim=len(temperatures), inputs=[material.to_warp(), t], outputs=out, device="cpu")
    return out[2].numpy()


def test_conductivity_profiles_are_continuous_or_mean():
    temps = [1679.0, 1679.01, 1703.0, 1726.99, 1727.0]
    lin = conductivities(Material(**STEEL_LIKE, conductivity_profile=ConductivityProfile.LINEAR), temps)
    mea = conductivities(Material(**STEEL_LIKE), temps)
    assert lin[1] == pytest.approx(19.3, abs=0.05) and lin[3] == pytest.approx(135.1, abs=0.05)
    assert lin[2] == pytest.approx(0.5 * (19.3 + 135.1), rel=1e-4)
    assert mea[1] == pytest.approx(0.5 * (19.3 + 135.1), rel=1e-5) and mea[0] == 19.3 and mea[4] == 135.1


def test_phase_follows_temperature(device):
    temps = np.array([1000.0, 1679.0, 1700.0, 1727.0, 2000.0])
    model, state = block(device, temperatures=temps, n=5, dim=1)
    Solver(model, SolverOptions(fixed_dt=1e-12)).advance(state, 1e-12)
    assert state.phase.numpy().tolist() == [0, 0, 1, 2, 2]
    assert np.all(state.peak_temperature.numpy() >= temps.astype(np.float32) - 1e-3)


def test_dirichlet_table_interpolates_and_clock_lands_on_stop(device):
    positions = lattice(1, [8, 1, 1], 0.1)
    material = Material(**STEEL_LIKE)
    flags = np.full(8, FLAG_FIXED | FLAG_DIRICHLET)
    model = Model.build(dim=1, dx=0.1, h_over_dx=1.5, material=material, positions=positions,
                        mass=np.full(8, 720.0), flags=flags, device=device)
    state = State.from_numpy(device, position=positions, density=np.full(8, 7200.0), temperature=np.full(8, 300.0))
    ramp = DirichletTemperature.from_function(lambda t, p: 300.0 + 1000.0 * t + p[:, 0], np.arange(8), positions,
                                              1.0, 0.25, device)
    solver = Solver(model, SolverOptions(fixed_dt=0.03), dirichlet=ramp)
    solver.advance(state, 0.7)
    time, steps = state.clock()
    assert time == 0.7 and steps == 24  # 23 steps of 0.03 s and one of 0.01 s, no sliver
    assert np.allclose(state.temperature.numpy(), 300.0 + 700.0 + positions[:, 0], atol=1e-3)
