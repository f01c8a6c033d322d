"""Checks that need no site: a value against its key's declaration (daemon.settings.schema),
a table against its dataclass, and the rules across keys. Each problem is one line naming
the key and what it accepts.

The rules across keys are data (RULES: the orders between two keys, ORDERS, with the level
table's own from alerts.levels, and the rest as Rule): these checks and the generated
reference both read them.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from alerts import levels
from daemon.mav.urls import ACCEPTED, listen_port, url_ok
from daemon.settings.schema import GUIDANCE_ACTIONS, Config


def _check(where: str, meta: Mapping, value):
    """The value converted to its kind, or a problem string naming the key."""
    kind = meta["kind"]
    if value is None and meta.get("optional"):
        return value, None
    if kind == "num":
        lo, hi = meta["range"]
        unit = f" {meta['unit']}" if meta["unit"] else ""
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if ok and math.isfinite(value) and lo <= value <= hi:
            return float(value), None
        return None, f"{where} = {value!r}: must be a number in [{lo}, {hi}]{unit}"
    if kind == "int":
        lo, hi = meta["range"]
        if isinstance(value, int) and not isinstance(value, bool) and lo <= value <= hi:
            return value, None
        return None, f"{where} = {value!r}: must be an integer in [{lo}, {hi}]"
    if kind == "choice":
        if value in meta["choices"]:
            return value, None
        return None, f"{where} = {value!r}: must be one of {', '.join(meta['choices'])}"
    if kind == "bool":
        if isinstance(value, bool):
            return value, None
        return None, f"{where} = {value!r}: must be true or false"
    if kind in ("paths", "names"):
        if isinstance(value, (list, tuple)) and all(isinstance(x, str) and x for x in value):
            return tuple(value), None
        what = "file paths" if kind == "paths" else "non-empty strings"
        return None, f"{where} = {value!r}: must be a list of {what}"
    if kind == "internal":
        return value, None
    if kind == "numbers":
        converted = _as_numbers(value)
        if converted is not None:
            return converted, None
        return None, f"{where} = {value!r}: must be a list of numbers (or of [a, b] pairs)"
    if isinstance(value, str) and value:
        return value, None
    return None, f"{where} = {value!r}: must be a non-empty string"


def _as_numbers(value, depth: int = 0):
    """A TOML list of finite numbers, or of lists of them (of lists: holes' rings), as
    tuples; None if not."""
    def number(x):
        return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)

    if not isinstance(value, (list, tuple)) or not value:
        return None
    if all(number(x) for x in value):
        return tuple(float(x) for x in value)
    if depth < 2 and all(isinstance(x, (list, tuple)) for x in value):
        inner = [_as_numbers(x, depth + 1) for x in value]
        return None if any(x is None for x in inner) else tuple(inner)
    return None


def build(cls, where: str, table, problems: list[str], internal: bool = False):
    """cls from a table, or None; each problem appended naming the key. internal: keys
    zone files set are accepted too."""
    if not isinstance(table, dict):
        problems.append(f"{where}: must be a table")
        return cls() if not where.startswith("[[") else None
    fields = {f.name: f for f in dataclasses.fields(cls)
              if internal or f.metadata.get("kind") != "internal"}
    values = {}
    for key, value in table.items():
        if key not in fields:
            problems.append(f"{where} {key}: unknown key (known: {', '.join(fields)})")
            continue
        converted, problem = _check(f"{where} {key}", fields[key].metadata, value)
        if problem:
            problems.append(problem)
        else:
            values[key] = converted
    for name, f in fields.items():
        if f.default is None and not f.metadata.get("optional") and name not in values:
            problems.append(f"{where} {name}: required")
            return None
    return cls(**values)


@dataclass(frozen=True)
class Order:
    """A rule across two keys ("section.key" each): key op other, op "<=" or ">="; why,
    said with the problem. The checks and the generated reference both read ORDERS."""

    key: str
    op: str
    other: str
    why: str

    def values(self, config: Config) -> tuple[float, float]:
        return _value(config, self.key), _value(config, self.other)

    def holds(self, config: Config) -> bool:
        a, b = self.values(config)
        return a <= b if self.op == "<=" else a >= b

    def problem(self, config: Config) -> str:
        a, b = self.values(config)
        return (f"{_bracketed(self.key)} = {a}: must be {self.op} {_bracketed(self.other)} "
                f"({b}): {self.why}")

    def text(self) -> str:
        return f"`{_bracketed(self.key)}` {self.op} `{_bracketed(self.other)}`: {self.why}"

    def problems(self, config: Config) -> list[str]:
        return [] if self.holds(config) else [self.problem(config)]


@dataclass(frozen=True)
class Rule:
    """A rule across keys other than an order: its line in the generated reference and the
    check that finds where a configuration breaks it (one problem a line, naming the keys).
    The checks and the reference both read RULES (and the site's, daemon.site.zone_checks)."""

    line: str
    check: Callable[[Config], list[str]]

    def text(self) -> str:
        return self.line

    def problems(self, config: Config) -> list[str]:
        return self.check(config)


def _value(config: Config, dotted: str) -> float:
    section, key = dotted.split(".")
    return getattr(getattr(config, section), key)


def _bracketed(dotted: str) -> str:
    section, key = dotted.split(".")
    return f"[{section}] {key}"


@dataclass(frozen=True)
class LevelSetting:
    """One level of the table (alerts.levels) resolved against a configuration: its
    look-ahead and the look-ahead within which constant velocity always raises it (s)."""

    level: levels.Level
    lookahead_s: float
    constant_velocity_s: float


def level_settings(config: Config) -> tuple[LevelSetting, ...]:
    """The level table as values of this configuration, least urgent first: the keys the
    table names are read here once, not by the scan."""
    return tuple(LevelSetting(level, _value(config, level.lookahead),
                              _value(config, level.constant_velocity))
                 for level in levels.TABLE)


def _level_orders() -> tuple[Order, ...]:
    """What the level table (alerts.levels) asks of the keys it names: a more urgent level
    looks no further ahead than a less urgent one, and a level's constant-velocity rule
    lies within its look-ahead."""
    out = [Order(lower.lookahead, ">=", higher.lookahead,
                 f"the {lower.name} looks at least as far ahead as the {higher.name}")
           for lower, higher in zip(levels.TABLE, levels.TABLE[1:])]
    out += [Order(level.constant_velocity, "<=", level.lookahead,
                  f"constant velocity's {level.name}s within it are {level.name}s within the "
                  f"{level.name} look-ahead")
            for level in levels.TABLE if level.constant_velocity != level.lookahead]
    return tuple(out)


ORDERS = _level_orders() + (
    Order("alerts.raise_scans", "<=", "alerts.window_scans",
          "an alert is raised by raise_scans of the last window_scans scans"),)


def keep_orders(config: Config, overrides: dict) -> dict:
    """overrides ({(section, key): value}) with what keeps ORDERS' ">=" rules: a key raised
    past the one that must stay at least as large (a warning look-ahead past the caution
    one) raises that one too, unless it is overridden itself."""
    out = dict(overrides)
    for order in ORDERS:
        key, other = tuple(order.key.split(".")), tuple(order.other.split("."))
        if order.op != ">=" or key in out or other not in out:
            continue
        if out[other] > _value(config, order.key):
            out[key] = out[other]
    return out


def _origin_problems(config: Config) -> list[str]:
    site = config.site
    given = [site.origin_lat_deg, site.origin_lon_deg, site.origin_alt_m]
    if any(v is not None for v in given) and any(v is None for v in given):
        return ["[site] origin_lat_deg, origin_lon_deg, origin_alt_m: give all three or none "
                "(none: the first valid fix is the origin)"]
    return []


def _drone_problems(config: Config) -> list[str]:
    problems = []
    names = [d.name for d in config.drones]
    for name in sorted({n for n in names if names.count(n) > 1}):
        problems.append(f"[[drones]] name = {name!r}: names must be unique")
    for d in config.drones:
        if d.url is not None and not url_ok(d.url):
            problems.append(f"[[drones]] url = {d.url!r} ({d.name}): must be a pymavlink "
                            f"connection string: {ACCEPTED}")
        if d.require_signed and not d.signing_key:
            problems.append(f"[[drones]] require_signed ({d.name}): needs a signing_key")
    return problems + _shared_url_checks(config.drones)


def _prefer_problems(config: Config) -> list[str]:
    prefer = config.guidance.prefer
    wrong = [p for p in prefer if p not in GUIDANCE_ACTIONS]
    if wrong or len(set(prefer)) < len(prefer) or not prefer:
        return [f"[guidance] prefer = {list(prefer)}: must name each of "
                f"{', '.join(GUIDANCE_ACTIONS)} at most once, and one at least"]
    return []


RULES: tuple[Order | Rule, ...] = ORDERS + (
    Rule("`[site] origin_lat_deg`, `origin_lon_deg`, `origin_alt_m`: all three or none",
         _origin_problems),
    Rule("`[[drones]]`: names unique; `require_signed` needs `signing_key`; drones sharing a "
         "url each give their own `sysid` and the same `baud`, `signing_key`, "
         "`require_signed`; two urls may not listen on one port", _drone_problems),
    Rule("`[guidance] prefer`: each of stop, climb, descend, turn, slow at most once, one "
         "at least", _prefer_problems),
)


def cross_checks(config: Config, rules=RULES) -> list[str]:
    """Every problem of the rules across keys (RULES, or those given), in their order."""
    return [p for rule in rules for p in rule.problems(config)]


LINK_SETTINGS = ("baud", "signing_key", "require_signed")  # one connection, one value


def array_of_tables(data: dict, key: str, cls, problems: list[str]) -> list:
    """The checked entries of `[[key]]` (an array of tables), each as cls."""
    raw = data.get(key, [])
    if not isinstance(raw, list):
        problems.append(f"[[{key}]]: must be an array of tables ([[{key}]])")
        raw = []
    built = (build(cls, f"[[{key}]]", entry, problems) for entry in raw)
    return [b for b in built if b is not None]


def _shared_url_checks(drones) -> list[str]:
    """Drones sharing a url share one connection (a router endpoint, a radio): each
    needs its sysid to be told apart, and the connection's settings must agree.
    Different urls listening on one port would fight over it: the kernel hands each
    datagram to one socket, so one drone would get everything and the other nothing."""
    problems = []
    by_url: dict[str, list] = {}
    for d in drones:
        if d.url is not None:
            by_url.setdefault(d.url, []).append(d)
    for url, group in by_url.items():
        if len(group) < 2:
            continue
        names = ", ".join(d.name for d in group)
        missing = [d.name for d in group if d.sysid is None]
        if missing:
            problems.append(f"[[drones]] url = {url!r} is shared by {names}: each needs its "
                            f"sysid, in [1, 255], to be told apart (missing: "
                            f"{', '.join(missing)})")
        ids = [(d.sysid, d.compid) for d in group if d.sysid is not None]
        for sysid in sorted({s for s, _ in ids if [i[0] for i in ids].count(s) > 1}):
            problems.append(f"[[drones]] url = {url!r}: sysid {sysid} is given to more than one "
                            f"of {names}; each drone on a shared url needs its own sysid")
        for key in LINK_SETTINGS:
            if len({getattr(d, key) for d in group}) > 1:
                problems.append(f"[[drones]] {key} ({names}): drones sharing url = {url!r} share "
                                "one connection and must give the same value")
    listeners: dict[tuple[str, int], str] = {}
    for url, group in by_url.items():
        port = listen_port(url)
        if port is None:
            continue
        other = listeners.setdefault(port, url)
        if other != url:
            problems.append(f"[[drones]] url = {url!r} ({group[0].name}) and {other!r} "
                            f"({by_url[other][0].name}) listen on the same port {port[1]}: give "
                            "them the same url (one connection, drones told apart by sysid) "
                            "or different ports")
    return problems
