"""Running a scenario into a run folder (CONTRACT.md): config, snapshots, checkpoints, summary, PNGs.

Everything that can be wrong with the input is found before the folder is touched: the
configuration is resolved and validated, the device checked and the simulation built first.
"""

from __future__ import annotations

import json
import logging
import shutil
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from warp_sph.diagnostics import energy_audit, energy_totals
from warp_sph.io import (
    append_snapshot,
    read_checkpoint,
    snapshot_arrays,
    write_checkpoint,
    write_text_atomic,
    write_xdmf,
)
from warp_sph.model import FLAG_DIRICHLET
from warp_sph.runtime import resolve_device

from .base import Scenario, Simulation, scenario_named
from .config import ConfigError, dumps, load_toml, resolve

__all__ = ["SimulationFailed", "RunRequest", "prepare_run", "execute_run"]

log = logging.getLogger("sph_slm")

RUN_FILES = ("config.toml", "summary.json", "particles.h5", "particles.xdmf", "checkpoint.h5")


class SimulationFailed(RuntimeError):
    """The simulation itself failed (non-finite values, blow-up): exit code 3."""


class RunRequest:
    """What ``sph-slm run`` was asked for, resolved and checked (no file written yet)."""

    def __init__(self, target, out=None, device=None, preset=None, sets=(), resume=False, force=False):
        if resume and force:
            raise ConfigError("--resume and --force: choose one")
        self.scenario, base, overlay = locate_scenario(target)
        self.out = Path(out) if out else Path("runs") / f"{self.scenario.name}-{preset or 'default'}"
        self.resume = resume
        self.force = force
        if resume:
            for name in ("config.toml", "checkpoint.h5"):
                if not (self.out / name).is_file():
                    raise ConfigError(f"{self.out / name}: no such file to resume from")
            saved = load_toml(self.out / "config.toml")
            preset = saved.get("run", {}).get("preset")
            saved.pop("run", None)
            overlay = saved
        self.config = resolve(base, None if resume else preset, list(sets), overlay)
        if resume:
            self.config["run"]["preset"] = preset
        self.device = resolve_device(device)
        if not resume and self.out.exists() and any(self.out.iterdir()) and not force:
            raise ConfigError(f"{self.out}: output folder exists and is not empty (use --force or --resume)")
        if self.out.exists() and not self.out.is_dir():
            raise ConfigError(f"{self.out}: exists and is not a folder")


def locate_scenario(target: str) -> tuple[Scenario, dict, dict | None]:
    """A built-in name, or a TOML file whose ``scenario.name`` names a built-in scenario."""
    if target.endswith(".toml"):
        overlay = load_toml(target)
        name = overlay.get("scenario", {}).get("name")
        if not isinstance(name, str):
            raise ConfigError(f"{target}: scenario.name is missing (it names a built-in scenario)")
        scenario = scenario_named(name)
        return scenario, load_toml(scenario.default_config), overlay
    scenario = scenario_named(target)
    return scenario, load_toml(scenario.default_config), None


def prepare_run(request: RunRequest) -> Simulation:
    """Build the simulation (errors here are input errors: nothing has been written)."""
    return request.scenario.build(request.config, request.device)


def execute_run(request: RunRequest, sim: Simulation, quiet: bool = False) -> dict:
    """Run to the end, writing the run folder; returns the summary. Raises SimulationFailed."""
    out, scenario, config = request.out, request.scenario, request.config
    records: list[dict] = []
    next_output, wall_before = 0, 0.0
    energy_start = energy_totals(sim.model, sim.state)
    if request.resume:
        sim.state, extra = read_checkpoint(out / "checkpoint.h5", request.device)
        records, next_output, wall_before = extra["records"], extra["next_output"], extra["wall_time_s"]
        energy_start = extra["energy_start"]
        log.info("resuming %s at t = %.6g s", out, sim.state.clock()[0])
    else:
        if request.force and out.exists():
            shutil.rmtree(out)
        out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "config.toml", dumps(config))
    checkpoint_every = float(config.get("numerics", {}).get("checkpoint_every_s", 600.0))
    attrs = {"scenario": scenario.name, "dim": sim.model.dim}
    # the audit closes only where no temperature is prescribed (a Dirichlet particle is a heat bath)
    audited = not np.any(sim.model.flags.numpy() & FLAG_DIRICHLET)
    start_wall = time.perf_counter()
    start_time, start_step = sim.state.clock()
    last_checkpoint = [time.perf_counter()]

    def save_checkpoint(k):
        write_checkpoint(out / "checkpoint.h5", sim.state, {
            "records": records, "next_output": k, "energy_start": energy_start,
            "wall_time_s": wall_before + time.perf_counter() - start_wall,
        })
        last_checkpoint[0] = time.perf_counter()

    bar = tqdm(total=sim.end_time, disable=quiet, unit="s(sim)", bar_format=(
        "{l_bar}{bar}| t={n:.4g}/{total:.4g} s [{elapsed}<{remaining}{postfix}]"))
    bar.update(start_time)

    def progress(t, step):
        bar.update(t - bar.n)
        wall = time.perf_counter() - start_wall
        if wall > 0 and step > start_step:
            bar.set_postfix_str(f"{sim.model.particle_count * (step - start_step) / wall:.3g} particle-steps/s")
        if time.perf_counter() - last_checkpoint[0] > checkpoint_every:
            save_checkpoint(next_output)

    try:
        for k in range(next_output, len(sim.output_times)):
            sim.solver.advance(sim.state, sim.output_times[k], progress=progress)
            snap = snapshot_arrays(sim.state, sim.model)
            check_finite(snap)
            append_snapshot(out / "particles.h5", snap, attrs)
            write_xdmf(out / "particles.h5", out / "particles.xdmf")
            record = scenario.measure(sim, snap)
            if audited:
                record["energy"] = energy_audit(energy_start, energy_totals(sim.model, sim.state))
                log.info("energy: deposited %.6g J, lost %.6g J, particles %+.6g J, residual %.2e",
                         record["energy"]["deposited_J"], record["energy"]["lost_J"],
                         record["energy"]["particle_energy_change_J"], record["energy"]["residual_rel"])
            records.append(record)
            next_output = k + 1
            save_checkpoint(next_output)
            log.info("t = %.6g s: snapshot %d written", snap["time"], k)
    finally:
        bar.close()
    wall = wall_before + time.perf_counter() - start_wall
    physical_time, steps = sim.state.clock()
    summary = {
        "scenario": scenario.name,
        "preset": config["run"]["preset"],
        "device": request.device,
        "particle_count": int(sim.model.particle_count),
        "step_count": int(steps),
        "physical_time_s": float(physical_time),
        "wall_time_s": float(wall),
        "particle_steps_per_s": float(sim.model.particle_count * steps / wall) if wall > 0 else 0.0,
    }
    if audited:
        summary["energy_audit"] = records[-1]["energy"]
    summary.update(scenario.summarize(config, records, snap))
    write_text_atomic(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    scenario.figures(config, records, out)
    return summary


def check_finite(snap: dict) -> None:
    """SimulationFailed naming the first particle with a non-finite field."""
    for field in ("position", "velocity", "density", "temperature"):
        values = np.asarray(snap[field])
        bad = ~np.isfinite(values.reshape(values.shape[0], -1)).all(axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            raise SimulationFailed(
                f"non-finite {field} at t = {snap['time']:.6g} s for particle id {int(snap['id'][i])} "
                f"(position {snap['position'][i].tolist()})"
            )
