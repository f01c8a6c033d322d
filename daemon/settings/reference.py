"""The configuration reference (docs/reference/configuration.md), generated from each key's
declaration (daemon.settings.schema), the rules across keys (daemon.settings.checks.RULES
and the site's) and the alert levels (alerts.levels) by `python docs/generate.py`."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from alerts import levels
from daemon.settings.checks import RULES
from daemon.settings.schema import SECTIONS, DroneConfig, ZoneConfig


def _default_text(f: dataclasses.Field) -> str:
    if f.default is None or f.default is dataclasses.MISSING:
        return "none" if f.metadata.get("optional") else "required"
    if isinstance(f.default, bool):
        return "true" if f.default else "false"
    if isinstance(f.default, str):
        return f'"{f.default}"'
    return f"{f.default:g}" if isinstance(f.default, float) else str(f.default)


def _accepts_text(meta: Mapping) -> str:
    kind = meta["kind"]
    if kind in ("num", "int"):
        lo, hi = meta["range"]
        what = "number" if kind == "num" else "integer"
        unit = f" {meta['unit']}" if meta.get("unit") else ""
        return f"{what} in [{lo:g}, {hi:g}]{unit}"
    if kind == "choice":
        return " \\| ".join(f'"{c}"' for c in meta["choices"])
    return {"bool": "true \\| false", "str": "non-empty string",
            "numbers": "list of numbers", "paths": "list of file paths",
            "names": "list of strings", "internal": "set by zone files only"}[kind]


def reference_markdown(rules=RULES, notes: tuple[str, ...] = ()) -> str:
    """The configuration reference, generated from each key's own metadata, the rules
    across keys (rules, each stated once as data; notes: what else the checks do) and the
    alert levels from alerts.levels by `python docs/generate.py`; tests/test_docs.py fails
    when the committed docs/reference/configuration.md is not what this returns."""
    out = ["# Configuration reference", "",
           "Generated from `daemon/settings/` by `python docs/generate.py`; do not edit by "
           "hand. A TOML file; `uav-stca check-config FILE` validates one (each problem names "
           "the key and its accepted range; unknown keys are errors). Units are SI, the frame "
           "ENU about the site origin. `configs/uav-stca.example.toml` is a commented example.",
           ""]
    tables = [(f"[{name}]", cls) for name, cls in SECTIONS.items()] + [
        ("[[drones]]", DroneConfig), ("[[zones]]", ZoneConfig)]
    for title, cls in tables:
        out += [f"## `{title}`", "", (cls.__doc__ or "").strip().replace("\n    ", " "), "",
                "| key | accepts | default | meaning |", "|---|---|---|---|"]
        for f in dataclasses.fields(cls):
            out.append(f"| `{f.name}` | {_accepts_text(f.metadata)} | {_default_text(f)} | "
                       f"{f.metadata['doc']} |")
        out.append("")
    out += ["## Checks across keys", ""] + [f"- {rule.text()}" for rule in rules] + [
            f"- {note}" for note in notes] + [
            "", "## Alert levels", "",
            "What each level looks ahead and what raises it (`alerts/levels.py`, read by the "
            "scan, the alert engine and the operator's messages).", "",
            "| level | look-ahead | constant velocity always raises it within | notice starts | "
            "severity | raised by |", "|---|---|---|---|---|---|"]
    for level in levels.TABLE:
        out.append(f"| {level.name} | `{level.lookahead}` | `{level.constant_velocity}` | "
                   f"`{level.prefix}` | {level.severity} | {level.raised_by} |")
    return "\n".join(out) + "\n"
