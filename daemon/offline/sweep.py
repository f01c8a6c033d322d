"""`uav-stca evaluate --sweep KEY=V1,V2,...`: every combination of settings over a
corpus of recorded encounters, in parallel over the cores.

KEY is a configuration key, `section.key` or a bare key that names one key of
the model, scan, alerts and tracker sections (`lookahead_s`, `interval_s`,
`caution_lookahead_s`, `velocity`, `shape`, ...). Values are parsed as that key's
kind and every combination is validated like a configuration file. A warning
look-ahead longer than the caution one raises the caution look-ahead with it
(as `replay --lookahead-s` does).
"""

from __future__ import annotations

import dataclasses
import itertools
import os
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

from daemon.config import SECTIONS, Config, ConfigError, keep_orders, with_overrides
from daemon.offline.evaluate import (
    FAILING,
    Encounter,
    PairResult,
    ZoneResult,
    evaluate_encounter,
    percentile,
)

SWEEP_SECTIONS = ("model", "scan", "alerts", "tracker")


@dataclass(frozen=True)
class Setting:
    """One combination: ((section, key), value) pairs, and its validated Config."""

    values: tuple[tuple[tuple[str, str], object], ...]
    config: Config

    @property
    def label(self) -> str:
        return ", ".join(f"{key}={value:g}" if isinstance(value, float) else f"{key}={value}"
                         for (_, key), value in self.values)


def _key(name: str) -> tuple[str, str]:
    if "." in name:
        section, key = name.split(".", 1)
        if section in SWEEP_SECTIONS and key in _fields(section):
            return section, key
        raise ConfigError([f"--sweep {name}: no such key (section.key in "
                           f"{', '.join(SWEEP_SECTIONS)})"])
    owners = [s for s in SWEEP_SECTIONS if name in _fields(s)]
    if len(owners) != 1:
        known = sorted({k for s in SWEEP_SECTIONS for k in _fields(s)})
        raise ConfigError([f"--sweep {name}: " + (
            f"in several sections ({', '.join(owners)}): write section.{name}" if owners
            else f"no such key (known: {', '.join(known)})")])
    return owners[0], name


def _fields(section: str) -> dict:
    return {f.name: f for f in dataclasses.fields(SECTIONS[section])}


def _value(section: str, key: str, text: str):
    kind = _fields(section)[key].metadata["kind"]
    if kind == "num":
        try:
            return float(text)
        except ValueError:
            pass
    elif kind == "int":
        try:
            return int(text)
        except ValueError:
            pass
    elif kind == "bool":
        if text in ("true", "false"):
            return text == "true"
    else:
        return text
    raise ConfigError([f"--sweep {section}.{key} = {text!r}: must be "
                       f"{'a number' if kind in ('num', 'int') else 'true or false'}"])


def settings(base: Config, sweeps: list[str]) -> list[Setting]:
    """Every combination of `KEY=V1,V2,...` sweeps over base; ConfigError naming the
    key and its accepted range on a bad key or value."""
    axes = []
    for item in sweeps:
        name, sep, values = item.partition("=")
        if not sep or not values:
            raise ConfigError([f"--sweep {item!r}: expected KEY=V1,V2,..."])
        section, key = _key(name.strip())
        axes.append([((section, key), _value(section, key, v.strip()))
                     for v in values.split(",") if v.strip()])
    out = []
    for combo in itertools.product(*axes):
        overrides = keep_orders(base, dict(combo))  # p past the caution: caution as far
        out.append(Setting(tuple(combo), with_overrides(base, overrides)))
    return out


def _run(task):
    index, encounter, config, min_lead_s, factor = task
    return index, evaluate_encounter(encounter, config, min_lead_s, factor)


def run(encounters: list[Encounter], grid: list[Setting], min_lead_s: float, factor: float,
        jobs: int | None = None, on_done=None) -> list[list[PairResult | ZoneResult]]:
    """Evaluate every encounter under every setting, over `jobs` processes (default:
    every core); on_done() after each (setting, encounter). Results per setting."""
    tasks = [(k, e, s.config, min_lead_s, factor) for k, s in enumerate(grid)
             for e in encounters]
    results: list[list[PairResult | ZoneResult]] = [[] for _ in grid]
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(tasks)))
    done: Iterator
    if jobs == 1:
        done = map(_run, tasks)
    else:
        pool = ProcessPoolExecutor(max_workers=jobs)
        done = pool.map(_run, tasks, chunksize=1)
    try:
        for k, pairs in done:
            results[k] += pairs
            if on_done is not None:
                on_done()
    finally:
        if jobs != 1:
            pool.shutdown()
    return results


def setting_row(setting: Setting, results: list[PairResult | ZoneResult]) -> dict:
    """One setting's line of the sweep table (and of its JSON)."""
    counts = {v: sum(r.verdict == v for r in results) for v in
              ("missed", "late", "nuisance", "near", "hit", "quiet", "untracked", "misguided")}
    leads = [r.warning_lead_s for r in results if r.warning_lead_s is not None]
    safe = counts["nuisance"] + counts["near"] + counts["quiet"]
    return {"event": "setting",
            "setting": {f"{s}.{k}": v for (s, k), v in setting.values},
            **counts,
            "warning_lead_median_s": _r(percentile(leads, 50)),
            "warning_lead_p10_s": _r(percentile(leads, 10)),
            "nuisance_rate": _r(counts["nuisance"] / safe) if safe else None,
            "passed": not any(counts[v] for v in FAILING)}


def _r(x):
    return None if x is None else round(x, 3) + 0.0


def plot(rows: list[dict], labels: list[str], path: str):
    """Warning lead (median; a line down to the p10) against nuisance rate, per setting."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 5.5))
    placed = sorted((r["warning_lead_median_s"], k) for k, r in enumerate(rows)
                    if r["warning_lead_median_s"] is not None)
    rates = [r["nuisance_rate"] or 0.0 for r in rows]
    for n, (median, k) in enumerate(placed):
        row, x = rows[k], rates[k]
        p10 = row["warning_lead_p10_s"]
        ax.plot([x, x], [p10, median], color=f"C{k % 10}", alpha=0.6)
        ax.plot([x], [median], "o", color=f"C{k % 10}")
        ax.plot([x], [p10], "v", color=f"C{k % 10}", alpha=0.6)
        fails = f"  ({row['missed']} missed, {row['late']} late)" if (
            row["missed"] or row["late"]) else ""
        ax.annotate(labels[k] + fails, (x, median), textcoords="offset points",
                    xytext=(8, -3 + 9 * (n % 2)), fontsize=8, color=f"C{k % 10}")
    ax.set_xlim(-0.02, max(0.2, max(rates, default=0) * 1.3))
    ax.set_xlabel("nuisance rate: nuisance warnings / pairs that never entered the volume")
    ax.set_ylabel("warning lead before entry (s): median (o), 10th percentile (v)")
    ax.set_title("uav-stca evaluate --sweep: lead against nuisance, per setting")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
