"""The rooms of the house and who may use whom, read from the source's imports (every
import, at module level or inside a function): a lower room never imports a higher one,
alerts/ imports nothing of daemon/, and no two modules import each other, however far
round. daemon/__init__.py says what each room is."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("daemon", "alerts", "sitl_scenarios")

# Bottom up: a module may import its own room and the rooms below it, never one above.
LAYERS = (
    ("alerts",),
    ("daemon.model",),
    ("daemon.em", "daemon.config"),
    ("daemon.tracking",),
    ("daemon.mav",),
    ("daemon.scan",),
    ("daemon.service",),
    ("daemon.offline",),
    ("daemon.dashboard",),
    ("daemon.cli", "daemon.__main__"),
    ("sitl_scenarios",),
)
BASE = ("daemon",)  # daemon/__init__.py: the version and the moved-module names, no imports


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
        else:
            continue
        for target in targets:
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def graph() -> dict[str, set[str]]:
    modules = project_modules()
    return {name: imports_of(path, name, modules) for name, path in modules.items()}


def layer(name: str) -> int:
    for rank, rooms in enumerate(LAYERS):
        if any(name == r or name.startswith(r + ".") for r in rooms):
            return rank
    assert name in BASE, f"{name}: in no room of tests/test_layers.py LAYERS; give it one"
    return -1


def test_no_room_imports_a_room_above_it():
    wrong = [f"{a} (room {layer(a)}) imports {b} (room {layer(b)})"
             for a, deps in sorted(graph().items()) for b in sorted(deps)
             if layer(b) > layer(a)]
    assert not wrong, "\n".join(wrong)


def test_the_model_uses_nothing_but_itself_and_alerts_nothing_of_daemon():
    g = graph()
    for name, deps in g.items():
        if name.startswith("daemon.model"):
            assert all(d.startswith("daemon.model") for d in deps), (name, deps)
        if name.startswith("alerts"):
            assert all(d.startswith("alerts") for d in deps), (name, deps)


def test_daemon_init_imports_no_project_module():
    assert graph()["daemon"] == set()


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


def test_no_import_cycle():
    g = graph()
    # A package's __init__ naming its own modules lazily is not a cycle of modules.
    for name, deps in g.items():
        g[name] = {d for d in deps if not (name + ".").startswith(d + ".")}
    assert cycles(g) == []


def test_the_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
