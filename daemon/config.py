"""Configuration: TOML in, validated frozen dataclasses out.

The load step, above the site: each key is declared once with its unit and accepted range
(daemon.settings.schema) and checked against it and the rules across keys
(daemon.settings.checks); zones' geometry and `[site] zones_files` are the site's to check
and read (daemon.site.zone_checks). An error names the key and its range, and unknown keys
are errors, not ignored. `configs/uav-stca.example.toml` documents every key.

Every name of the schema and the checks is importable from here as it always was.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from daemon.settings import reference
from daemon.settings.checks import (
    LINK_SETTINGS,
    ORDERS,
    LevelSetting,
    Order,
    Rule,
    array_of_tables,
    build,
    cross_checks,
    keep_orders,
    level_settings,
)
from daemon.settings.checks import RULES as KEY_RULES
from daemon.settings.schema import (
    SECTIONS,
    SHAPE_KEYS,
    ZONE_KINDS,
    ZONE_SHAPES,
    AlertsConfig,
    Config,
    ConfigError,
    DroneConfig,
    MarginsConfig,
    ModelConfig,
    OutputConfig,
    ScanConfig,
    ServiceConfig,
    SiteConfig,
    TrackerConfig,
    ZoneConfig,
)
from daemon.site.geometry import (
    needs_origin,
    ring_m,
    zone_center_m,
    zone_holes_m,
    zone_vertices_m,
)
from daemon.site.zone_checks import FILES_NOTE, ZONE_RULES, file_zones, zone_from_table

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

__all__ = [
    "LINK_SETTINGS", "ORDERS", "SECTIONS", "SHAPE_KEYS", "ZONE_KINDS", "ZONE_SHAPES",
    "AlertsConfig", "Config", "ConfigError", "DroneConfig", "LevelSetting", "MarginsConfig",
    "ModelConfig", "Order", "OutputConfig", "RULES", "Rule", "ScanConfig", "ServiceConfig",
    "SiteConfig", "TrackerConfig", "ZoneConfig", "config_from_dict", "keep_orders",
    "level_settings", "load_config", "needs_origin", "reference_markdown", "ring_m",
    "with_overrides", "zone_center_m", "zone_from_table", "zone_holes_m", "zone_vertices_m",
]


RULES = KEY_RULES + ZONE_RULES  # every rule across keys, as the checks and the reference read


def reference_markdown() -> str:
    """The configuration reference (docs/reference/configuration.md): every key, every rule
    across keys (RULES) and how zone files are read."""
    return reference.reference_markdown(RULES, (FILES_NOTE,))


def config_from_dict(data: dict, base_dir=None) -> Config:
    """Validate a parsed TOML document; raise ConfigError listing every problem.
    base_dir: where [site] zones_files are relative to (default: the working directory)."""
    problems: list[str] = []
    sections = {}
    for key, table in data.items():
        if key in SECTIONS:
            sections[key] = build(SECTIONS[key], f"[{key}]", table, problems)
        elif key not in ("drones", "zones"):
            problems.append(f"[{key}]: unknown section (known: {', '.join(SECTIONS)}, drones, "
                            "zones)")
    drones = array_of_tables(data, "drones", DroneConfig, problems)
    zones = array_of_tables(data, "zones", ZoneConfig, problems)
    site = sections.get("site") or SiteConfig()
    from_files, zone_files = file_zones(site, base_dir, problems, {z.name for z in zones})
    config = Config(**sections, drones=tuple(drones), zones=tuple(zones),
                    file_zones=tuple(from_files),
                    source_dir=None if base_dir is None else str(base_dir),
                    zone_files=tuple(zone_files))
    problems += cross_checks(config, RULES)
    if problems:
        raise ConfigError(problems)
    return config


def load_config(path) -> Config:
    """Read and validate a TOML file; ConfigError on any problem, naming the file."""
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except OSError as exc:
        raise ConfigError([f"{path}: cannot read ({exc.strerror or exc})"]) from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError([f"{path}: not valid TOML ({exc})"]) from exc
    return config_from_dict(data, Path(path).parent)


def with_overrides(config: Config, overrides: dict[tuple[str, str], object]) -> Config:
    """A copy with (section, key) -> value overrides, validated like the file."""
    data: dict[str, Any] = {name: dataclasses.asdict(getattr(config, name))
                            for name in SECTIONS}
    for (section, key), value in overrides.items():
        data[section][key] = value
    for table in data.values():
        for key in [k for k, v in table.items() if v is None]:
            del table[key]
    data["drones"] = [{k: v for k, v in dataclasses.asdict(d).items() if v is not None}
                      for d in config.drones]
    data["zones"] = [{k: v for k, v in dataclasses.asdict(z).items() if v is not None}
                     for z in config.zones]
    return config_from_dict(data, config.source_dir)

