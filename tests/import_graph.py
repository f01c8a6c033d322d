"""The project's import graph, read from the source (every import, at module level or inside
a function), and the rooms of the house bottom up (daemon/__init__.py says what each is).
Used by tests/test_layers.py and tests/test_message_path.py."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("daemon", "alerts", "sitl_scenarios")

# Bottom up: a module may import its own room and the rooms below it, never one above.
LAYERS = (
    ("alerts",),
    ("daemon.model",),
    ("daemon.autopilots",),  # what each autopilot family does its own way
    ("daemon.mav.urls",),  # the connection-string grammar, read by the config's checks
    ("daemon.settings",),  # the configuration's keys and the checks needing no site
    ("daemon.em", "daemon.site"),  # the site: zones the config names, their geometry
    ("daemon.config",),  # loading a configuration: its keys, its zone files, their checks
    ("daemon.guidance",),  # resolution advice: pure, over the model's paths and pipeline
    ("daemon.tracking",),
    ("daemon.mav",),
    ("daemon.scan", "daemon.scan_zones", "daemon.scan_guidance"),
    ("daemon.service",),
    ("daemon.offline",),
    ("daemon.dashboard",),
    ("daemon.cli", "daemon.__main__"),
    ("sitl_scenarios",),
)
BASE = ("daemon",)  # daemon/__init__.py: the version, no imports


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def project_modules() -> dict[str, Path]:
    return {module_name(p): p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")}


def imports_of(path: Path, name: str, known) -> set[str]:
    """The project modules a file imports (resolving `from package import module`)."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[:len(package.split(".")) - node.level + 1]
                                + ([base] if base else []))
            targets = [f"{base}.{a.name}" for a in node.names] + [base]
        elif isinstance(node, ast.Call) and _dynamic_import(node):
            targets = [node.args[0].value]  # importlib.import_module("daemon.x"), __import__
        else:
            continue
        for target in targets:
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def _dynamic_import(call: ast.Call) -> bool:
    """importlib.import_module(...), import_module(...) or __import__(...) of a literal name."""
    f = call.func
    name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else None
    return (name in ("import_module", "__import__") and bool(call.args)
            and isinstance(call.args[0], ast.Constant) and isinstance(call.args[0].value, str))


def graph() -> dict[str, set[str]]:
    modules = project_modules()
    return {name: imports_of(path, name, modules) for name, path in modules.items()}


def layer(name: str) -> int:
    for rank, rooms in enumerate(LAYERS):
        if any(name == r or name.startswith(r + ".") for r in rooms):
            return rank
    assert name in BASE, f"{name}: in no room of tests/test_layers.py LAYERS; give it one"
    return -1


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in g.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def package_of(name: str) -> str:
    """The package a module belongs to for the package-cycle test: `daemon.X` for daemon's
    subpackages and top-level modules, `alerts`, `sitl_scenarios`; a module that is a room of
    its own (`daemon.mav.urls`, below the configuration that checks urls with it) counts as
    its own package."""
    rooms = [r for rank in LAYERS for r in rank if r.count(".") >= 2]
    for room in rooms:
        if name == room or name.startswith(room + "."):
            return room
    parts = name.split(".")
    return ".".join(parts[:2]) if parts[0] == "daemon" else parts[0]


def package_graph(g: dict[str, set[str]]) -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for name, deps in g.items():
        for dep in deps:
            if package_of(name) != package_of(dep):
                out.setdefault(package_of(name), set()).add(package_of(dep))
    return out
