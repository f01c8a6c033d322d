"""Configuration: every key validated, errors name the key and its range."""

import dataclasses
import re
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from daemon.cli import main
from daemon.config import (
    ORDERS,
    RULES,
    SECTIONS,
    Config,
    ConfigError,
    Rule,
    config_from_dict,
    keep_orders,
    load_config,
    reference_markdown,
)

EXAMPLE = Path(__file__).resolve().parent.parent / "configs" / "uav-stca.example.toml"


def test_example_config_is_valid_and_documents_every_key():
    config = load_config(EXAMPLE)
    assert [d.name for d in config.drones] == ["alpha", "bravo"]
    text = EXAMPLE.read_text()
    for section, cls in SECTIONS.items():
        assert f"[{section}]" in text
        for f in dataclasses.fields(cls):
            assert re.search(rf"^#?\s*{f.name}\s*=", text, re.M), f"{section}.{f.name} undocumented"


def test_example_values_are_the_defaults():
    config = load_config(EXAMPLE)
    assert dataclasses.replace(config, drones=()) == Config()


@pytest.mark.parametrize("doc,needle", [
    ({"model": {"horizontal_m": -1}},
     "[model] horizontal_m = -1: must be a number in [0.1, 1000] m"),
    ({"model": {"shape": "sphere"}},
     "[model] shape = 'sphere': must be one of ellipsoid, cylinder"),
    ({"scan": {"interval_s": "fast"}}, "[scan] interval_s = 'fast'"),
    ({"alerts": {"raise_scans": 2.5}}, "[alerts] raise_scans = 2.5: must be an integer"),
    ({"margins": {"enabled": "yes"}}, "[margins] enabled = 'yes': must be true or false"),
    ({"model": {"lookahed_s": 3}}, "[model] lookahed_s: unknown key"),
    ({"modle": {}}, "[modle]: unknown section"),
    ({"drones": [{"url": "udpin:0.0.0.0:1"}]}, "[[drones]] name: required"),
    ({"drones": [{"name": "a"}, {"name": "a"}]}, "names must be unique"),
    ({"alerts": {"caution_lookahead_s": 5}}, "caution_lookahead_s = 5.0: must be >="),
    ({"site": {"origin_lat_deg": 1.0}}, "give all three or none"),
    ({"model": {"vertical_m": float("nan")}}, "[model] vertical_m = nan"),
    ({"model": {"horizontal_m": True}}, "[model] horizontal_m = True"),
])
def test_bad_values_name_the_key_and_range(doc, needle):
    with pytest.raises(ConfigError) as info:
        config_from_dict(doc)
    assert any(needle in p for p in info.value.problems), info.value.problems


def test_every_problem_is_reported_at_once():
    with pytest.raises(ConfigError) as info:
        config_from_dict({"model": {"horizontal_m": 0, "vertical_m": 0}, "scan": {"x": 1}})
    assert len(info.value.problems) == 3


toml_values = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=True),
                        st.text(max_size=5), st.booleans(), st.lists(st.integers(), max_size=2),
                        st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


@given(st.dictionaries(st.sampled_from([*SECTIONS, "drones", "other"]),
                       st.dictionaries(st.text(max_size=12), toml_values, max_size=4),
                       max_size=4))
def test_any_document_is_either_a_config_or_a_config_error(doc):
    try:
        config_from_dict(doc)
    except ConfigError as exc:
        assert exc.problems and all(isinstance(p, str) and p for p in exc.problems)


def test_malformed_toml_and_missing_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[model\nshape = ")
    assert main(["check-config", str(bad)]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    assert main(["check-config", str(tmp_path / "none.toml")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_check_config_ok(capsys):
    assert main(["check-config", str(EXAMPLE)]) == 0
    assert "ok (2 drones, ellipsoid 5 m / 2 m, p = 10 s" in capsys.readouterr().out


def test_check_config_lists_each_problem(tmp_path, capsys):
    f = tmp_path / "c.toml"
    f.write_text("[model]\nhorizontal_m = -1\nfoo = 2\n")
    assert main(["check-config", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith(str(f)) for line in err)


def test_config_error_survives_pickling_with_its_problems():
    import pickle

    from daemon.config import ConfigError

    err = pickle.loads(pickle.dumps(ConfigError(["[site] origin_alt_m: unknown key"])))
    assert err.problems == ["[site] origin_alt_m: unknown key"]
    assert str(err) == "[site] origin_alt_m: unknown key"


TOML_PIECES = [*'[]="\\.,#\n ab_19xzm{}', "shape", "interval_s", "[model]", "[[drones]]",
               "horizontal_m = ", "url", "1e999", "-0", "true"]


@given(st.lists(st.sampled_from(TOML_PIECES), max_size=30).map("".join))
def test_any_text_as_a_config_file_is_a_config_or_a_config_error(tmp_path_factory, text):
    from daemon.config import load_config

    path = tmp_path_factory.mktemp("cfg") / "fuzz.toml"
    path.write_text(text)
    try:
        load_config(str(path))
    except ConfigError as exc:
        assert exc.problems and all(isinstance(p, str) and p for p in exc.problems)


def test_reaction_longer_than_the_warning_look_ahead_is_refused_naming_both_keys():
    with pytest.raises(ConfigError) as err:
        config_from_dict({"model": {"lookahead_s": 2.0, "reaction_s": 5.0}})
    assert "[model] reaction_s = 5.0: must be <= [model] lookahead_s (2.0)" in str(err.value)


@pytest.mark.parametrize("order", ORDERS, ids=lambda o: f"{o.key}{o.op}{o.other}")
def test_every_rule_across_keys_is_checked_and_in_the_reference(order):
    """The rules across keys are data (daemon.config.ORDERS, two from the level table):
    breaking each is refused naming both keys and the values, and the generated reference
    states each."""
    base = Config()
    section, key = order.key.split(".")
    other = getattr(getattr(base, order.other.split(".")[0]), order.other.split(".")[1])
    broken = other + 1 if order.op == "<=" else other - 1
    with pytest.raises(ConfigError) as refused:
        config_from_dict({section: {key: broken}})
    said = str(refused.value)
    assert f"[{section}] {key} = {broken}" in said and f"must be {order.op}" in said
    assert f"[{order.other.split('.')[0]}] {order.other.split('.')[1]} ({other})" in said
    assert order.text() in reference_markdown()


# One configuration breaking each rule across keys that is not an order (RULES' Rule).
BREAKS = {
    "`[site] origin_lat_deg`": {"site": {"origin_lat_deg": 52.0, "origin_lon_deg": 4.0}},
    "`[[drones]]`": {"drones": [{"name": "a", "url": "udpin:0.0.0.0:14550"},
                                {"name": "a", "url": "udpin:0.0.0.0:14551"}]},
    "`[guidance] prefer`": {"guidance": {"prefer": ["stop", "hover"]}},
    "`[[zones]]`": {"zones": [{"name": "z", "kind": "obstacle", "shape": "box",
                               "center_m": [0, 0, 1], "size_m": [1, -1, 1]}]},
}


@pytest.mark.parametrize("rule", [r for r in RULES if isinstance(r, Rule)],
                         ids=lambda r: r.text()[:20])
def test_every_other_rule_across_keys_is_checked_and_in_the_reference(rule):
    """The rules that are not orders are data too (daemon.config.RULES' Rule): the reference
    states each as the rule says it, and a configuration breaking it is refused with the
    problems that rule's own check finds. (The reference once left out a zone's caution
    look-ahead rule the checks kept.)"""
    assert f"- {rule.text()}" in reference_markdown()
    doc = next(d for start, d in BREAKS.items() if rule.text().startswith(start))
    with pytest.raises(ConfigError) as refused:
        config_from_dict(doc)
    found = rule.problems(dataclasses.replace(Config(), **_built(doc)))
    assert found and all(p in refused.value.problems for p in found)


def _built(doc: dict) -> dict:
    """The Config fields of a document, built without its rules across keys checked."""
    from daemon.settings.checks import array_of_tables, build
    from daemon.settings.schema import DroneConfig, ZoneConfig

    problems: list[str] = []
    out = {key: build(SECTIONS[key], f"[{key}]", table, problems)
           for key, table in doc.items() if key in SECTIONS}
    out["drones"] = tuple(array_of_tables(doc, "drones", DroneConfig, problems))
    out["zones"] = tuple(array_of_tables(doc, "zones", ZoneConfig, problems))
    assert not problems
    return out


def test_every_rule_across_keys_has_a_configuration_that_breaks_it():
    others = [r.text() for r in RULES if isinstance(r, Rule)]
    assert all(any(text.startswith(start) for start in BREAKS) for text in others)
    assert len(RULES) == len(ORDERS) + len(others)


def test_the_level_table_gives_the_look_ahead_rules():
    keys = {(o.key, o.op, o.other) for o in ORDERS}
    assert ("alerts.caution_lookahead_s", ">=", "model.lookahead_s") in keys
    assert ("model.reaction_s", "<=", "model.lookahead_s") in keys


def test_a_warning_look_ahead_past_the_caution_one_takes_the_caution_with_it():
    base = Config()
    assert keep_orders(base, {("model", "lookahead_s"): 30.0}) == {
        ("model", "lookahead_s"): 30.0, ("alerts", "caution_lookahead_s"): 30.0}
    both = {("model", "lookahead_s"): 30.0, ("alerts", "caution_lookahead_s"): 25.0}
    assert keep_orders(base, both) == both  # overridden itself: refused later, not changed
    assert keep_orders(base, {("model", "lookahead_s"): 8.0}) == {("model", "lookahead_s"): 8.0}


def test_the_level_table_is_resolved_to_values_once():
    """Each level of alerts.levels as this configuration's numbers: the caution's and the
    warning's look-aheads, and the look-ahead of constant velocity's rule for each."""
    from daemon.config import level_settings

    cfg = config_from_dict({"model": {"lookahead_s": 8.0, "reaction_s": 2.0},
                            "alerts": {"caution_lookahead_s": 15.0}})
    caution, warning = level_settings(cfg)
    assert (caution.level.name, caution.lookahead_s, caution.constant_velocity_s) == (
        "caution", 15.0, 15.0)
    assert (warning.level.name, warning.lookahead_s, warning.constant_velocity_s) == (
        "warning", 8.0, 2.0)
