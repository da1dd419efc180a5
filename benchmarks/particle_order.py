"""Does the order of the particles in memory matter? The bench's track-scan step (``sph-slm bench``'s
case, list path) timed with the particles as the powder sampler emits them (lattice order), in a
random order, and sorted along a Morton curve of 2h cells.

    python benchmarks/particle_order.py [--device cpu] [--size 100000] [--steps 5]

The sampler writes the substrate and each bed column in lattice order, so neighbours are already
close in memory; the script measures how much that is worth and whether a cell sort adds to it.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
import warp as wp

from scenarios.bench import seeded_case
from warp_sph.runtime import init_warp, resolve_device


def morton_order(positions: np.ndarray, cell: float) -> np.ndarray:
    """Permutation sorting positions [m] (N, 3) along the Morton (Z-order) curve of cubic cells."""
    c = np.floor((positions - positions.min(axis=0)) / cell).astype(np.int64)
    code = np.zeros(len(positions), dtype=np.int64)
    for bit in range(21):
        for axis in range(3):
            code |= ((c[:, axis] >> bit) & 1) << (3 * bit + axis)
    return np.argsort(code, kind="stable")


def permute(sim, order: np.ndarray) -> None:
    """Reorder every per-particle array of the model and the state in place."""
    n = sim.model.particle_count
    arrays = [sim.model.mass, sim.model.flags, sim.model.ids]
    arrays += [getattr(sim.state, f.name) for f in dataclasses.fields(sim.state)]
    for array in arrays:
        if array.shape[0] == n:
            array.assign(array.numpy()[order])
    sim.solver.prepare(sim.state)


def time_steps(sim, steps: int, device: str) -> float:
    sim.solver.run_steps(sim.state, 2)
    wp.synchronize_device(device)
    start = time.perf_counter()
    sim.solver.run_steps(sim.state, steps)
    wp.synchronize_device(device)
    return (time.perf_counter() - start) / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--size", type=int, default=100_000)
    parser.add_argument("--steps", type=int, default=5)
    args = parser.parse_args()
    init_warp()
    device = resolve_device(args.device)
    print(f"track-scan step, list path, on {device}: seconds per step by particle order")
    for name in ("sampled", "random", "morton"):
        sim = seeded_case(args.size, device)
        x = sim.state.position.numpy()
        n = len(x)
        if name == "random":
            permute(sim, np.random.default_rng(0).permutation(n))
        elif name == "morton":
            permute(sim, morton_order(x, 2.0 * sim.model.h))
        seconds = time_steps(sim, args.steps, device)
        print(f"{name:>8s} {n:8d} particles {seconds:8.4f} s/step {n / seconds:10.3g} particle-steps/s", flush=True)


if __name__ == "__main__":
    main()
