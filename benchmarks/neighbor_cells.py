"""How wide should the hash grid's cells be? A complete neighbour-list build of the bench's case
(``sph-slm bench``'s track-scan step) timed with cells of the search radius r, r/2 and r/3.

    python benchmarks/neighbor_cells.py [--device cuda] [--size 500000] [--repeats 10]

A query visits (2k + 1)³ cells of width r/k: 27 r³ of candidates for k = 1, 15.6 r³ for k = 2,
12.7 r³ for k = 3, for more cell lookups. ``neighbors.CELLS_PER_RADIUS`` holds the choice.
"""

from __future__ import annotations

import argparse
import time

import warp as wp

from scenarios.bench import seeded_case
from scenarios.config import parse_assignment
from warp_sph import neighbors
from warp_sph.runtime import init_warp, resolve_device


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default=None)
    parser.add_argument("--size", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    init_warp()
    device = resolve_device(args.device)
    sim = seeded_case(args.size, device, "list", [parse_assignment(s) for s in args.set])
    x, model, reference = sim.state.position, sim.model, sim.solver.neighbors
    print(f"{model.particle_count} particles on {device}, search radius {reference.radius * 1e6:.3f} um")
    chosen = neighbors.CELLS_PER_RADIUS
    try:
        for k in (1, 2, 3):
            neighbors.CELLS_PER_RADIUS = k
            nl = neighbors.NeighborList(model.particle_count, reference.radius, model.bounds, period=model.period,
                                        max_neighbors=reference.max_neighbors, device=device)
            nl.build(x)
            wp.synchronize_device(device)
            start = time.perf_counter()
            for _ in range(args.repeats):
                nl.build(x)
            wp.synchronize_device(device)
            seconds = (time.perf_counter() - start) / args.repeats
            print(f"cells of r/{k}: {nl.cell * 1e6:.3f} um, complete build {seconds * 1e3:.3f} ms, "
                  f"mean count {nl.count.numpy().mean():.1f}")
    finally:
        neighbors.CELLS_PER_RADIUS = chosen


if __name__ == "__main__":
    main()
