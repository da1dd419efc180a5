"""Scenario configuration: TOML files, presets, ``--set`` overrides, and validation in one place.

A scenario's TOML file is its own schema: every key it holds is a valid key, typed by its default
value; a preset or ``--set`` may change values but never add keys. Range rules (``RULES``) add the
physical limits, with units, keyed by dotted name. Every error is a :class:`ConfigError`, whose
message is one line naming the key.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import tomllib
from pathlib import Path
from typing import Any

import tomli_w

__all__ = ["ConfigError", "Rule", "RULES", "load_toml", "parse_assignment", "resolve", "dumps", "get"]


class ConfigError(ValueError):
    """Bad input: a one-line message naming the key, file or value."""


@dataclasses.dataclass(frozen=True)
class Rule:
    """Limits of a numeric key: ``gt``/``ge``/``lt``/``le`` bounds, the unit shown in messages."""

    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    unit: str = ""
    choices: tuple = ()

    def check(self, key: str, value: Any) -> None:
        values = value if isinstance(value, list) else [value]
        unit = f" {self.unit}" if self.unit else ""
        for v in values:
            if self.choices:
                if v not in self.choices:
                    raise ConfigError(f"{key}: {v!r} is not one of {', '.join(map(repr, self.choices))}")
                continue
            if isinstance(v, str):
                continue
            if self.gt is not None and not v > self.gt:
                raise ConfigError(f"{key}: must be > {self.gt:g}{unit}, got {v!r}")
            if self.ge is not None and not v >= self.ge:
                raise ConfigError(f"{key}: must be >= {self.ge:g}{unit}, got {v!r}")
            if self.lt is not None and not v < self.lt:
                raise ConfigError(f"{key}: must be < {self.lt:g}{unit}, got {v!r}")
            if self.le is not None and not v <= self.le:
                raise ConfigError(f"{key}: must be <= {self.le:g}{unit}, got {v!r}")


_POS = {"gt": 0.0}
_NONNEG = {"ge": 0.0}

RULES: dict[str, Rule] = {
    # numerics
    "numerics.dim": Rule(choices=(1, 2, 3)),
    "numerics.dx": Rule(**_POS, lt=1.0, unit="m"),
    "numerics.h_over_dx": Rule(ge=1.0, le=3.0),
    "numerics.dt": Rule(**_NONNEG, lt=10.0, unit="s"),
    "numerics.max_dt": Rule(**_POS, unit="s"),
    "numerics.end_time": Rule(**_POS, le=1.0e6, unit="s"),
    "numerics.output_times": Rule(**_POS, unit="s"),
    "numerics.cfl_acoustic": Rule(**_POS, le=1.0),
    "numerics.cfl_viscous": Rule(**_POS, le=1.0),
    "numerics.cfl_capillary": Rule(**_POS, le=1.0),
    "numerics.cfl_thermal": Rule(**_POS, le=1.0),
    "numerics.max_neighbors": Rule(ge=0, le=4096),
    "numerics.chunk": Rule(ge=1, le=100000),
    "numerics.rows": Rule(ge=1, le=100000),
    "numerics.checkpoint_every_s": Rule(**_POS, unit="s of wall time"),
    # materials
    "material.rest_density": Rule(**_POS, unit="kg/m^3"),
    "material.cp_solid": Rule(**_POS, unit="J/(kg K)"),
    "material.cp_liquid": Rule(**_POS, unit="J/(kg K)"),
    "material.latent_heat": Rule(**_NONNEG, unit="J/kg"),
    "material.solidus": Rule(**_POS, unit="K"),
    "material.liquidus": Rule(**_POS, unit="K"),
    "material.chi_solid": Rule(**_POS, unit="W/(m K)"),
    "material.chi_liquid": Rule(**_POS, unit="W/(m K)"),
    "material.expansion": Rule(**_NONNEG, unit="1/K"),
    "material.viscosity": Rule(**_NONNEG, unit="Pa s"),
    "material.latent_profile": Rule(choices=("uniform", "parabolic")),
    "material.conductivity_profile": Rule(choices=("mean", "linear")),
    # lasers, losses, blocks and measurements (spot-melt, track-scan)
    "laser.power": Rule(**_NONNEG, le=1.0e6, unit="W"),
    "laser.spot_radius": Rule(**_POS, lt=1.0, unit="m"),
    "laser.reflectivity": Rule(ge=0.0, lt=1.0),
    "laser.absorption": Rule(**_POS, unit="1/m"),
    "laser.profile": Rule(choices=("seed", "gaussian")),
    "laser.distribution": Rule(**_POS),
    "laser.entry": Rule(choices=("fixed", "surface")),
    "laser.speed": Rule(**_POS, le=100.0, unit="m/s"),
    "laser.on": Rule(**_NONNEG, unit="s"),
    "laser.off": Rule(**_POS, unit="s"),
    "losses.convection": Rule(**_NONNEG, unit="W/(m^2 K)"),
    "losses.emissivity": Rule(ge=0.0, le=1.0),
    "losses.ambient": Rule(**_POS, unit="K"),
    "block.length_x": Rule(**_POS, lt=1.0, unit="m"),
    "block.length_y": Rule(**_POS, lt=1.0, unit="m"),
    "block.depth": Rule(**_POS, lt=1.0, unit="m"),
    "block.initial_temperature": Rule(**_POS, unit="K"),
    "measure.melt_threshold": Rule(choices=("liquidus", "solidus")),
    # the Stefan case
    "stefan.length": Rule(**_POS, unit="m"),
    "stefan.boundary_table_dt": Rule(**_POS, unit="s"),
}


def load_toml(path: str | Path) -> dict:
    """Parse a TOML file; a missing or broken file is a ConfigError naming it."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: not valid TOML ({e})") from None
    except OSError as e:
        raise ConfigError(f"{path}: cannot be read ({e.strerror})") from None


def dumps(config: dict) -> str:
    return tomli_w.dumps(config)


def parse_assignment(text: str) -> tuple[str, Any]:
    """``KEY=VALUE`` of ``--set``: VALUE parsed as TOML where it parses, else taken as a string."""
    if "=" not in text:
        raise ConfigError(f"--set {text}: expected KEY=VALUE")
    key, raw = (part.strip() for part in text.split("=", 1))
    if not key:
        raise ConfigError(f"--set {text}: empty key")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def _keys(config: dict, prefix: str = "") -> list[str]:
    out = []
    for k, v in config.items():
        name = f"{prefix}{k}"
        out.append(name)
        if isinstance(v, dict):
            out.extend(_keys(v, name + "."))
    return out


def _unknown(key: str, schema: dict) -> ConfigError:
    known = _keys(schema)
    close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
    hint = f" (did you mean {close[0]}?)" if close else ""
    return ConfigError(f"{key}: unknown key{hint}")


def _type_name(value: Any) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "an array",
            dict: "a table"}.get(type(value), type(value).__name__)


def _coerce(key: str, value: Any, default: Any) -> Any:
    """``value`` typed like ``default`` (an int passes for a float), else a ConfigError."""
    if isinstance(default, bool) or isinstance(value, bool):
        if isinstance(default, bool) and isinstance(value, bool):
            return value
    elif isinstance(default, float) and isinstance(value, (int, float)):
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{key}: must be a finite number, got {value}")
        return value
    elif isinstance(default, int) and isinstance(value, int):
        return value
    elif isinstance(default, str) and isinstance(value, str):
        return value
    elif isinstance(default, list) and isinstance(value, list):
        if default:
            return [_coerce(f"{key}[{i}]", v, default[0]) for i, v in enumerate(value)]
        return value
    elif isinstance(default, dict) and isinstance(value, dict):
        return value
    raise ConfigError(f"{key}: expected {_type_name(default)}, got {value!r}")


def _merge(schema: dict, target: dict, override: dict, prefix: str) -> None:
    for k, v in override.items():
        name = f"{prefix}{k}"
        if k not in schema:
            raise _unknown(name, schema if not prefix else {**schema})
        if isinstance(schema[k], dict):
            if not isinstance(v, dict):
                raise ConfigError(f"{name}: expected a table, got {v!r}")
            _merge(schema[k], target[k], v, name + ".")
        else:
            target[k] = _coerce(name, v, schema[k])


def _set_dotted(schema: dict, target: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    node_schema, node = schema, target
    for depth, part in enumerate(parts):
        if not isinstance(node_schema, dict) or part not in node_schema:
            raise _unknown(key, schema)
        if depth == len(parts) - 1:
            if isinstance(node_schema[part], dict):
                if not isinstance(value, dict):
                    raise ConfigError(f"{key}: is a table; set one of its keys instead")
                _merge(node_schema[part], node[part], value, key + ".")
            else:
                node[part] = _coerce(key, value, node_schema[part])
        node_schema, node = node_schema[part], node.get(part) if isinstance(node, dict) else None


def get(config: dict, key: str) -> Any:
    node = config
    for part in key.split("."):
        node = node[part]
    return node


def _check_rules(config: dict, prefix: str = "") -> None:
    for k, v in config.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            _check_rules(v, name + ".")
        else:
            rule = RULES.get(name)
            if rule is not None:
                rule.check(name, v)


def resolve(base: dict, preset: str | None, assignments: list[tuple[str, Any]], overlay: dict | None = None) -> dict:
    """The resolved configuration: ``base`` without its presets, then ``overlay`` (a user's TOML
    file), the preset, and the ``--set`` assignments, in that order, checked against the schema
    (the keys and types of ``base``) and ``RULES``. The result records the preset's name."""
    presets = base.get("presets", {})
    schema = {k: v for k, v in base.items() if k != "presets"}
    config = copy.deepcopy(schema)
    if overlay:
        _merge(schema, config, {k: v for k, v in overlay.items() if k != "presets"}, "")
        presets = {**presets, **overlay.get("presets", {})}
    if preset is not None:
        if preset not in presets:
            names = ", ".join(sorted(presets)) or "none"
            raise ConfigError(f"--preset {preset}: unknown preset (this scenario has: {names})")
        _merge(schema, config, presets[preset], "")
    for key, value in assignments:
        _set_dotted(schema, config, key, value)
    _check_rules(config)
    config.setdefault("run", {})["preset"] = preset or "default"
    return config
