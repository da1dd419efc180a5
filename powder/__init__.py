"""Powder beds for laser powder bed fusion: size distributions, rain-and-settle packing, SPH sampling.

The bed lies on the substrate, whose top is z = 0; lengths in metres, masses in kg, SI throughout.

    bed = generate_bed("uniform:17e-6:25e-6", box=(0.5e-3, 0.16e-3), layer_height=0.03e-3, seed=0)
    particles = sample_bed(bed, dx=2.5e-6, substrate_thickness=0.04e-3, density=8020.0)
    write_bed(bed, "bed.h5"); write_particles(particles, "particles.h5")

See docs/powder.md for the model, the definitions (packing fraction of a layer) and measured figures.
"""

from .discretize import ParticleSet, sample_bed, sample_mesh
from .distributions import ByVolume, LogNormal, Mono, Normal, SizeDistribution, Tabulated, Uniform, parse_psd
from .io import export_bed_mesh, plot_bed, read_bed, read_particles, write_bed, write_particles
from .packing import Bed, generate_bed, rain_and_settle, recoater_cut

__all__ = [
    "Bed",
    "ByVolume",
    "LogNormal",
    "Mono",
    "Normal",
    "ParticleSet",
    "SizeDistribution",
    "Tabulated",
    "Uniform",
    "export_bed_mesh",
    "generate_bed",
    "parse_psd",
    "plot_bed",
    "rain_and_settle",
    "read_bed",
    "read_particles",
    "recoater_cut",
    "sample_bed",
    "sample_mesh",
    "write_bed",
    "write_particles",
]
