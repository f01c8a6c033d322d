"""The rooms of the house and who may use whom, read from the source's imports (every
import, at module level or inside a function): a lower room never imports a higher one,
alerts/ imports nothing of daemon/, and no two modules import each other, however far
round. daemon/__init__.py says what each room is."""

from tests.import_graph import cycles, graph, layer, package_graph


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


def test_no_import_cycle():
    g = graph()
    # A package's __init__ naming its own modules lazily is not a cycle of modules.
    for name, deps in g.items():
        g[name] = {d for d in deps if not (name + ".").startswith(d + ".")}
    assert cycles(g) == []


def test_no_package_imports_a_package_that_imports_it():
    # The configuration once read zone files through daemon.site while the site read the
    # configuration: no cycle of modules, but one of packages. Loading is above the site now.
    assert cycles(package_graph(graph())) == []


def test_the_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_an_import_by_importlib_is_an_import_too(tmp_path):
    from tests.import_graph import imports_of

    source = tmp_path / "m.py"
    source.write_text("import importlib\n"
                      "def f():\n"
                      "    a = importlib.import_module('daemon.cli')\n"
                      "    return a, __import__('daemon.scan')\n")
    known = {"daemon.cli": None, "daemon.scan": None, "daemon.model": None}
    assert imports_of(source, "daemon.model.x", known) == {"daemon.cli", "daemon.scan"}
