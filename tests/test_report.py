"""`uav-stca replay --report`: the encounter report, in its three formats."""

import json
import re
from pathlib import Path

import pytest

from daemon.cli import main

pytest.importorskip("matplotlib")
FOLDER = Path(__file__).resolve().parent.parent / "sitl_scenarios" / "recorded"


def tlogs(name):
    return [str(FOLDER / name / "drone1.tlog"), str(FOLDER / name / "drone2.tlog")]


def series_of(path):
    text = path.read_text()
    match = re.search(r'<script type="application/json" id="uav-stca-series">(.*?)</script>',
                      text, re.S)
    return text, json.loads(match.group(1))


def test_html_report_has_the_separation_series_alert_bands_and_closest_approach(tmp_path):
    out = tmp_path / "head_on.html"
    assert main(["replay", *tlogs("a_head_on_same_alt"), "--report", str(out)]) == 0
    text, series = series_of(out)
    assert "<svg" in text and "plan view" in text and "horizontal separation" in text
    (pair,) = series["pairs"]
    assert pair["drones"] == ["drone1", "drone2"]
    assert len(pair["time_s"]) == len(pair["horizontal_m"]) == len(pair["level"]) > 100
    assert {"caution", "warning"} <= set(pair["level"])
    # The recorded closest approach (scenario.json, from 10 ms-interpolated positions).
    truth = json.loads((FOLDER / "a_head_on_same_alt" / "scenario.json").read_text())
    cpa = truth["closest_approach"]
    assert pair["closest"]["horizontal_m"] == pytest.approx(cpa["horizontal_m"], abs=0.3)
    t_cpa = series["start_unix_s"] + pair["closest"]["time_s"]
    assert t_cpa == pytest.approx(cpa["time_unix"], abs=0.3)
    # Alert points: the warning came before the closest approach.
    warning = next(a for a in series["alerts"] if a["level"] == "warning")
    assert warning["time_s"] < pair["closest"]["time_s"]
    assert set(warning["positions"]) == {"drone1", "drone2"}


def test_svg_and_png_reports(tmp_path):
    svg, png = tmp_path / "r.svg", tmp_path / "r.png"
    assert main(["replay", *tlogs("b_crossing_90deg_vsep10"), "--report", str(svg)]) == 0
    assert main(["replay", *tlogs("b_crossing_90deg_vsep10"), "--report", str(png)]) == 0
    assert "vertical separation" in svg.read_text()
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_report_with_a_bad_suffix_is_refused_before_replaying(tmp_path, capsys):
    assert main(["replay", *tlogs("a_head_on_same_alt"), "--report",
                 str(tmp_path / "r.pdf")]) == 2
    assert "must end in .html, .svg or .png" in capsys.readouterr().err


def test_the_report_lists_the_zone_alerts(tmp_path):
    site = Path(__file__).resolve().parent / "data" / "head_on_zones.toml"
    out = tmp_path / "head_on.html"
    assert main(["replay", *tlogs("a_head_on_same_alt"), "--config", str(site),
                 "--report", str(out)]) == 0
    text, series = series_of(out)
    assert "<h2>Zone alerts</h2>" in text and "obstacle pillar" in text
    alerts = [z for z in series["zone_alerts"] if z["event"] == "alert"]
    assert {z["drone"] for z in alerts} == {"drone1", "drone2"}
    assert all(z["zone"] == "pillar" for z in alerts)


def test_the_report_plots_and_lists_each_warnings_advice(tmp_path):
    """Issue 38: the advised manoeuvre is drawn on the plan view from where the drone was,
    and listed with its free bands; each drone's advice once per change of words."""
    out = tmp_path / "head_on.html"
    assert main(["replay", *tlogs("head_on"), "--report", str(out)]) == 0
    text, series = series_of(out)
    advice = series["advice"]
    first = {a["drone"]: a for a in advice[:2]}
    assert first["drone1"]["text"].startswith("ADVISE CLIMB TO ") and first["drone1"]["resolves"]
    assert first["drone2"]["text"] == "ADVISE CONTINUE" and first["drone2"]["path_m"] == []
    assert len(first["drone1"]["path_m"]) == 21 and "height" in first["drone1"]["bands"]
    for name in ("drone1", "drone2"):  # listed where the words changed, not every scan
        said = [a["text"] for a in advice if a["drone"] == name]
        assert all(b != c for b, c in zip(said, said[1:]))
    assert "<h2>Advice</h2>" in text and "advised manoeuvre" in text
    assert "ADVISE CLIMB TO" in text
