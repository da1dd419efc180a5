"""Benchmark and figures of the powder package (docs/powder.md quotes its output).

    python benchmarks/bench_powder.py [--json FILE]

1. rain-and-settle of 1e5 spheres (mono 25 um and uniform 17-25 um, periodic 2.5 x 2.5 mm box), after a
   warm-up drop that loads the compiled Warp kernel; target <= 60 s on one CPU core;
2. the soft-contact relaxation of those 1e5 spheres (no target, for information);
3. sampling the seed bed onto about 1e6 SPH particles (sc, dx = 1.25 um, substrate 20 um); target <= 10 s;
4. phi_layer of the seed's bed (0.5 x 0.16 mm, H = 30 um, relaxed) over seeds 0..4 for mono:25e-6 and
   uniform:17e-6:25e-6, mean +- std; target std <= 0.015;
5. Visscher-Bolsterli bulk check: monodisperse, 12 x 12 diameters, ~27 diameters deep: phi and mean
   coordination in the slab 4 diameters away from floor and top (expected 0.58 +- 0.01 and 6).
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core: numpy's threads off (Warp's CPU kernel is serial)

import argparse
import json
import time

import numpy as np

from powder import generate_bed, parse_psd, rain_and_settle, sample_bed
from powder.metrics import coordination_numbers, max_overlap, packing_profile
from powder.relax import relax


def bench_rain(results):
    rain_and_settle(np.full(100, 25e-6), (0.5e-3, 0.5e-3), seed=0)  # loads (or compiles) the kernel
    for spec in ("mono:25e-6", "uniform:17e-6:25e-6"):
        rng = np.random.default_rng(0)
        d = parse_psd(spec).sample(100_000, rng)
        start = time.perf_counter()
        pile = rain_and_settle(d, (2.5e-3, 2.5e-3), rng)
        elapsed = time.perf_counter() - start
        overlap = max_overlap(pile.centers, pile.radii, pile.box)
        results[f"rain_1e5_{spec}_s"] = elapsed
        print(f"rain-and-settle 1e5 spheres {spec:22s} {elapsed:7.2f} s   (pile {pile.centers[:, 2].max() * 1e3:.2f} mm "
              f"high, largest overlap {overlap:.1e} d, {int(np.sum(pile.status < 0))} stuck)")
    start = time.perf_counter()
    moved = relax(pile.centers, pile.radii, pile.box)
    elapsed = time.perf_counter() - start
    results["relax_1e5_s"] = elapsed
    print(f"relaxation of those 1e5 spheres (400 steps)    {elapsed:7.2f} s   (largest overlap "
          f"{max_overlap(moved, pile.radii, pile.box):.1e} d)")


def bench_sample(results):
    bed = generate_bed("mono:25e-6", box=(0.5e-3, 0.16e-3), layer_height=0.03e-3, seed=0)
    start = time.perf_counter()
    particles = sample_bed(bed, 1.25e-6, 0.02e-3, 8020.0)
    elapsed = time.perf_counter() - start
    results["sample_particles"] = len(particles)
    results["sample_s"] = elapsed
    print(f"sampling {len(particles):,} SPH particles (sc, dx = 1.25 um)      {elapsed:7.2f} s   "
          f"(grain volume error {100 * particles.volume_error:+.2f} %)")


def bench_seed_layers(results):
    for spec in ("mono:25e-6", "uniform:17e-6:25e-6"):
        phis = [generate_bed(spec, box=(0.5e-3, 0.16e-3), layer_height=0.03e-3, seed=s).packing_fraction
                for s in range(5)]
        mean, std = float(np.mean(phis)), float(np.std(phis))
        results[f"phi_layer_{spec}"] = {"mean": mean, "std": std, "values": phis}
        print(f"phi_layer seed bed {spec:22s} {mean:.4f} +- {std:.4f} over seeds 0..4 "
              f"({'ok' if std <= 0.015 else 'ABOVE'} the 0.015 limit)")


def bench_bulk(results):
    d = 1e-3
    pile = rain_and_settle(np.full(4000, d), (12 * d, 12 * d), seed=5)
    c, r = pile.centers, pile.radii
    z0, z1 = 4 * d, c[:, 2].max() - 4 * d
    phi = float(packing_profile(c, r, pile.box, [z0, z1])[0])
    z = coordination_numbers(c, r, pile.box, tolerance=1e-7)
    bulk = (c[:, 2] > z0) & (c[:, 2] < z1)
    results["bulk_phi"] = phi
    results["bulk_coordination"] = float(z[bulk].mean())
    print(f"bulk (12 x 12 d, {c[:, 2].max() / d:.0f} d deep, slab {z0 / d:.0f}..{z1 / d:.0f} d): phi = {phi:.4f}, "
          f"mean coordination {z[bulk].mean():.3f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="also write the figures to this JSON file")
    args = parser.parse_args()
    results = {}
    bench_rain(results)
    bench_sample(results)
    bench_seed_layers(results)
    bench_bulk(results)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as stream:
            json.dump(results, stream, indent=2)


if __name__ == "__main__":
    main()
