"""`uav-stca evaluate`: verdicts on the recorded corpus and on synthetic encounters
made for each verdict, JUnit XML, exit status, expected.toml, bad input, sweeps."""

import contextlib
import io
import json
import math
import subprocess
import sys
from pathlib import Path
from xml.etree import ElementTree

import pytest

from daemon.cli import main
from tests.mavlink_fixtures import flight

ROOT = Path(__file__).resolve().parent.parent
RECORDED = ROOT / "sitl_scenarios" / "recorded"
CV_CONFIG = ROOT / "tests" / "data" / "constant_velocity.toml"
T0 = 1_797_000_000.0

# What each recorded encounter is, with the default settings (p = 10 s, motion
# "manoeuvre+intent", a warning at least 3 s before entry): tail_climb's climb starts
# 3 s before the closest approach: the mission's climb straight up, read from the tlog,
# is warned 5.8 s before entry (the track alone: 1.8 s, late), and its third entry (a
# LAND 3 m beside a landed drone) 9 s before, the landing predicted to stop on the
# ground. stop_short_8m stops 3 m outside the volume by plan (constant velocity
# warns; the default does not); circling_concentric passes 7.8 m apart on waypoint
# circles: quiet with the missions the ground stations uploaded (read from the tlogs),
# where the turn model alone warned (near).
RECORDED_VERDICTS = {
    "a_head_on_same_alt": "hit", "approach_stop_3m": "hit", "b_crossing_90deg_vsep10": "quiet",
    "c_parallel_15m": "quiet", "circling_concentric": "quiet", "circling_opposite": "hit",
    "crossing_miss_12m": "quiet", "crossing_same_alt": "hit", "crossing_vsep10": "quiet",
    "d_hover_approach_stop_3m": "hit", "head_on": "hit", "hover_point_pass": "hit",
    "overtake": "hit", "parallel_15m": "quiet", "sim_head_on_gps_noise": "hit",
    "sim_turn_in": "hit", "stop_short_8m": "quiet", "tail_climb": "hit", "turn_in": "hit",
    "vertical_stack": "quiet", "wing_sides": "quiet",
    # Flown on PX4 SITL (and mixed_head_on: drone1 ArduPilot, drone2 PX4), 2026-12-17.
    "px4_head_on": "hit", "px4_crossing_same_alt": "hit", "px4_circling_opposite": "hit",
    "px4_stop_short_8m": "quiet", "px4_turn_in": "hit", "mixed_head_on": "hit",
    # Issue 36, flown on ArduCopter SITL 2026-12-24: a corner into a lane 8 m beside the
    # other's (AUTO), a head-on out of a hover, concentric circles (8 m counterclockwise at
    # 3 m/s, 20 m clockwise at 4 m/s) flown by streamed setpoints in GUIDED, with their
    # velocity and as positions alone (sitl_scenarios/guided.py).
    "lane_corner": "quiet", "hover_head_on": "hit", "guided_circles": "quiet",
    "guided_target_circles": "quiet",
    # Issue 38, 2026-12-24: drone2 descending onto drone1 (ArduCopter SITL); and flown by
    # operators who followed the advice (--operators follow; expected.toml: followed), the
    # same scenarios warned and kept outside the volume: resolved.
    "descend_onto": "hit", "follow_head_on": "resolved", "px4_follow_head_on": "resolved",
    "follow_crossing_same_alt": "resolved", "follow_overtake": "resolved",
    # 2026-12-25: descend_onto again (drone2 flies back west after its descent, so that it
    # does not land on drone1's spot), and followed: drone2 told to stop eight times.
    "follow_descend_onto": "resolved",
    # The same on PX4 SITL, 2026-12-25, without and with following.
    "px4_overtake": "hit", "px4_descend_onto": "hit", "px4_follow_crossing_same_alt": "resolved",
    "px4_follow_overtake": "resolved", "px4_follow_descend_onto": "resolved",
}
# The single-drone zone recordings (each folder carries its site.toml): (encounter, zone).
RECORDED_ZONE_VERDICTS = {
    ("zones_crossing", "paint bay"): "hit", ("zones_crossing", "fuselage"): "quiet",
    ("zones_crossing", "safe height"): "hit", ("zones_stop_short", "fuselage"): "quiet",
    ("zones_stop_short", "safe height"): "quiet",
    # Issue 36: GUIDED take-offs to 4 m under a 12 m ceiling; the second climbs on to 20 m.
    ("guided_takeoff", "hangar"): "quiet", ("guided_climb_through", "hangar"): "hit",
    # Issue 38, 2026-12-25: a drone on a mission through the fuselage (ArduCopter SITL);
    # flown by an operator who followed the advice (stop), kept out of it: resolved.
    ("into_fuselage", "fuselage"): "hit", ("into_fuselage", "safe height"): "quiet",
    ("follow_into_fuselage", "fuselage"): "resolved",
    ("follow_into_fuselage", "safe height"): "quiet",
    # The same on PX4 SITL, followed; landed away from home, its altitude estimate rose
    # 1.2 m after it disarmed: still where it landed, not sinking.
    ("px4_into_fuselage", "fuselage"): "hit", ("px4_into_fuselage", "safe height"): "quiet",
    ("px4_follow_into_fuselage", "fuselage"): "resolved",
    ("px4_follow_into_fuselage", "safe height"): "quiet",
}
CONSTANT_VELOCITY_CHANGES = {"stop_short_8m": "near", "turn_in": "late", "tail_climb": "late",
                             "px4_stop_short_8m": "near", "sim_turn_in": "late",
                             "lane_corner": "near",
                             # A descent seen only once under way (as tail_climb); and the
                             # followed flights, whose drones moved apart on the default's
                             # advice before constant velocity would have warned: quiet.
                             "descend_onto": "late", "follow_head_on": "quiet",
                             "px4_follow_head_on": "quiet", "follow_crossing_same_alt": "quiet",
                             "follow_overtake": "quiet", "px4_follow_overtake": "quiet"}


def run(capsys, *argv):
    code = main(["evaluate", *map(str, argv)])
    out = capsys.readouterr()
    return code, out.out, out.err


def evaluate(*argv) -> tuple[int, str]:
    """(exit status, stdout) of `uav-stca evaluate ARGV`, in this process."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = main(["evaluate", *map(str, argv)])
    return code, out.getvalue()


# The whole corpus takes seconds per model: each is evaluated once for the tests here.
@pytest.fixture(scope="module")
def recorded_default():
    return evaluate(RECORDED, "--json")


@pytest.fixture(scope="module")
def recorded_cv():
    return evaluate(RECORDED, "--json", "--config", CV_CONFIG)


def lines(out):
    """(pair rows, summary); zone rows are left out (zone_lines)."""
    rows = [json.loads(line) for line in out.splitlines()]
    return [r for r in rows[:-1] if "zone" not in r], rows[-1]


def zone_lines(out):
    rows = [json.loads(line) for line in out.splitlines()]
    return {(Path(r["encounter"]).name, r["zone"]): r for r in rows if "zone" in r}


def test_every_recorded_encounter_gets_its_verdict_and_the_corpus_passes(recorded_default):
    code, out = recorded_default
    pairs, summary = lines(out)
    assert {Path(p["encounter"]).name: p["verdict"] for p in pairs} == RECORDED_VERDICTS
    assert {k: z["verdict"] for k, z in zone_lines(out).items()} == RECORDED_ZONE_VERDICTS
    assert code == 0 and summary["passed"] is True and summary["verdicts"]["late"] == 0
    for p in pairs:
        assert p["drones"] == ["drone1", "drone2"]
        no_sim_state = any(k in p["encounter"] for k in ("sim_", "px4_", "mixed_"))
        assert p["truth"] == ("telemetry" if no_sim_state else "sim_state")
        if p["verdict"] == "hit":
            assert p["warning_lead_s"] >= 3.0 and p["first_entry_unix_s"] is not None
            assert p["flown_cpa_horizontal_m"] < 5.0
        if p["verdict"] == "quiet":
            assert p["first_entry_unix_s"] is None and p["warning_lead_s"] is None


def test_the_default_model_warns_earlier_than_constant_velocity_and_not_for_a_planned_stop(
        recorded_default, recorded_cv):
    """Before (the paper's constant velocity) and after (the default manoeuvre+intent)
    on the recorded SITL flights: the circling, tail-climb, accelerating head-on and
    turn-in encounters are warned earlier; the drone stopping short by plan is warned
    for only by constant velocity."""
    before = {Path(p["encounter"]).name: p for p in lines(recorded_cv[1])[0]}
    after = {Path(p["encounter"]).name: p for p in lines(recorded_default[1])[0]}
    changed = {name: before[name]["verdict"] for name in before
               if before[name]["verdict"] != after[name]["verdict"]}
    assert changed == CONSTANT_VELOCITY_CHANGES
    for name in ("circling_opposite", "tail_climb", "head_on", "turn_in", "px4_turn_in",
                 "px4_circling_opposite"):
        assert after[name]["warning_lead_s"] > before[name]["warning_lead_s"] + 0.2, name
    for name, p in after.items():  # and no conflict is warned later
        if before[name]["warning_lead_s"] is not None:
            assert p["warning_lead_s"] >= before[name]["warning_lead_s"], name


def test_no_recorded_warning_is_lowered_and_raised_again_before_the_closest_approach(
        recorded_default, recorded_cv):
    """Issue 18: a warning that drops while the drones still converge is a defect. Not in
    a flight whose operators followed the advice: the manoeuvre clears the warning, and a
    ground station that goes back to its mission at the CLEAR is warned again
    (follow_overtake: the overtaking drone told to stop six times; follow_descend_onto:
    the descending one eight times)."""
    for _, out in (recorded_default, recorded_cv):
        pairs, _ = lines(out)
        flown_as_is = [p for p in pairs if not _followed(p["encounter"])]
        assert flown_as_is and all(p["rewarned"] == 0 for p in flown_as_is)
    pairs, _ = lines(recorded_default[1])
    assert any(p["rewarned"] for p in pairs if _followed(p["encounter"]))


def _followed(folder: str) -> bool:
    """Whether an encounter folder's expected.toml says its operators followed the advice."""
    import tomllib

    expected = Path(folder) / "expected.toml"
    return expected.exists() and tomllib.loads(expected.read_text()).get("followed", False)


def test_a_warning_raised_again_before_the_closest_approach_is_counted():
    from daemon.offline.evaluate import rewarned

    spans = [(10.0, 12.0), (13.0, 20.0), (25.0, 26.0)]
    assert rewarned(spans, 22.0) == 1  # the second; the third came after the closest approach
    assert rewarned(spans, None) == 2 and rewarned(spans[:1], 22.0) == 0


def test_a_lower_minimum_lead_passes_the_corpus():
    code, out = evaluate(RECORDED, "--json", "--min-lead-s", "0.5")
    assert code == 0 and lines(out)[1]["passed"] is True


def test_junit_has_one_testcase_per_pair_and_a_failure_for_each_late_one(tmp_path):
    """With a minimum lead of 6 s some recorded warnings are late (the corpus passes at the
    default 3 s): JUnit fails exactly the pairs the JSON lines call late (both written
    by one run)."""
    junit = tmp_path / "evaluate.xml"
    code, out = evaluate(RECORDED, "--json", "--junit", junit, "--min-lead-s", "6")
    rows = lines(out)[0] + list(zone_lines(out).values())
    late = sorted(Path(p["encounter"]).name for p in rows if p["verdict"] == "late")
    assert late  # a_head_on_same_alt (5.3 s), tail_climb (5.8 s), ...
    suite = ElementTree.parse(junit).getroot()
    assert code == 1 and suite.tag == "testsuite"
    cases = suite.findall("testcase")
    assert len(cases) == len(RECORDED_VERDICTS) + len(RECORDED_ZONE_VERDICTS) \
        == int(suite.get("tests"))
    failed = [c for c in cases if c.find("failure") is not None]
    assert sorted(Path(c.get("classname")).name for c in failed) == late
    assert {c.find("failure").get("type") for c in failed} == {"late"}
    assert suite.get("failures") == str(len(late))


def line(start, end, duration_s):
    """A straight flight from start to end (ENU m) over duration_s."""
    vel = tuple((e - s) / duration_s for s, e in zip(start, end))

    def at(t):
        t = min(t, duration_s)
        return tuple(s + v * t for s, v in zip(start, vel)), vel
    return at


def turn_away(start, vel, turn_at_s, new_vel):
    """Flies vel until turn_at_s, then new_vel (an instant turn)."""
    def at(t):
        if t <= turn_at_s:
            return tuple(s + v * t for s, v in zip(start, vel)), vel
        p = [s + v * turn_at_s for s, v in zip(start, vel)]
        return tuple(q + v * (t - turn_at_s) for q, v in zip(p, new_vel)), new_vel
    return at


def encounter(folder: Path, a, b, duration_s=30.0, truth=False, **kw) -> Path:
    """Two drones' tlogs in folder (SIM_STATE along the same tracks if truth)."""
    folder.mkdir(parents=True)
    for name, track, sysid in (("alpha", a, 1), ("bravo", b, 2)):
        flight(folder / f"{name}.tlog", T0, track, duration_s, sysid=sysid,
               truth=(lambda t, track=track: track(t)[0]) if truth else None, **kw.get(name, {}))
    return folder


def verdict_of(capsys, folder, *extra):
    code, out, err = run(capsys, folder, "--json", *extra)
    pairs, summary = lines(out)
    assert len(pairs) == 1, err
    return code, pairs[0]


def test_a_head_on_conflict_is_a_hit_with_its_lead(tmp_path, capsys):
    folder = encounter(tmp_path / "head_on", line((-60, 0, 10), (60, 0, 10), 24),
                       line((60, 1, 10), (-60, 1, 10), 24))
    code, pair = verdict_of(capsys, folder)
    assert code == 0 and pair["verdict"] == "hit" and pair["truth"] == "telemetry"
    # Entry when 10 m/s closing brings them within sqrt(24) m of the 1 m miss line.
    assert pair["first_entry_unix_s"] == pytest.approx(T0 + 0.01 + (120 - math.sqrt(24)) / 10,
                                                       abs=0.05)
    assert 3.0 <= pair["warning_lead_s"] <= 10.5


def test_the_same_head_on_with_a_higher_minimum_lead_is_late(tmp_path, capsys):
    folder = encounter(tmp_path / "head_on", line((-60, 0, 10), (60, 0, 10), 24),
                       line((60, 1, 10), (-60, 1, 10), 24))
    code, pair = verdict_of(capsys, folder, "--min-lead-s", "15")
    assert code == 1 and pair["verdict"] == "late" and pair["min_lead_s"] == 15.0


def test_warned_then_turned_away_far_is_a_nuisance_and_near_is_near(tmp_path, capsys):
    # Head-on until 7 s (warned: a conflict 5 s ahead), then both turn away north/south.
    a = turn_away((-60, 0, 10), (5, 0, 0), 7.0, (5, -4, 0))
    far = turn_away((60, 0.5, 10), (-5, 0, 0), 7.0, (-5, 4, 0))
    code, pair = verdict_of(capsys, encounter(tmp_path / "far", a, far))
    assert pair["verdict"] == "nuisance" and code == 1
    assert pair["warnings"] >= 1 and pair["flown_cpa_normalized"] > 2.0
    # Turning away later and more gently, they pass 6-10 m apart: near, not failing.
    a = turn_away((-60, 0, 10), (5, 0, 0), 9.5, (5, -1.2, 0))
    close = turn_away((60, 0.5, 10), (-5, 0, 0), 9.5, (-5, 1.2, 0))
    code, pair = verdict_of(capsys, encounter(tmp_path / "close", a, close))
    assert pair["verdict"] == "near" and code == 0
    assert 1.0 < pair["flown_cpa_normalized"] <= 2.0


def test_a_conflict_flown_after_the_telemetry_stopped_is_untracked(tmp_path, capsys):
    # SIM_STATE (the truth) goes on; bravo's GLOBAL_POSITION_INT stops at 3 s of 24: the
    # daemon lost the track and could not warn; it tracked bravo for a quarter of its flight.
    folder = encounter(tmp_path / "deaf", line((-60, 0, 10), (60, 0, 10), 24),
                       line((60, 1, 10), (-60, 1, 10), 24), truth=True,
                       bravo={"telemetry_until_s": 3.0})
    code, pair = verdict_of(capsys, folder)
    assert pair["truth"] == "sim_state" and pair["verdict"] == "untracked" and code == 1
    assert pair["warning_lead_s"] is None and pair["first_entry_unix_s"] is not None
    assert pair["flown_cpa_horizontal_m"] == pytest.approx(1.0, abs=0.05)  # still measured


def test_a_safe_pass_is_quiet(tmp_path, capsys):
    folder = encounter(tmp_path / "apart", line((-60, 0, 10), (60, 0, 10), 24),
                       line((60, 20, 10), (-60, 20, 10), 24))
    code, pair = verdict_of(capsys, folder)
    assert code == 0 and pair["verdict"] == "quiet" and pair["warnings"] == 0


def test_expected_toml_states_the_truth(tmp_path, capsys):
    folder = encounter(tmp_path / "head_on", line((-60, 0, 10), (60, 0, 10), 24),
                       line((60, 1, 10), (-60, 1, 10), 24))
    (folder / "expected.toml").write_text("conflict = false\n")
    code, pair = verdict_of(capsys, folder)  # warned, stated no conflict, flown inside
    assert pair["stated"] is True and pair["verdict"] == "near" and pair["entries"] == 0
    (folder / "expected.toml").write_text(
        'min_lead_s = 1.0\n[[pairs]]\ndrones = ["bravo", "alpha"]\nmin_lead_s = 12.0\n')
    code, pair = verdict_of(capsys, folder)  # the pair's own entry wins
    assert pair["min_lead_s"] == 12.0 and pair["verdict"] == "late"
    safe = encounter(tmp_path / "apart", line((-60, 0, 10), (60, 0, 10), 24),
                     line((60, 20, 10), (-60, 20, 10), 24))
    (safe / "expected.toml").write_text("conflict = true\n")
    code, pair = verdict_of(capsys, safe)  # stated a conflict, nothing warned
    assert pair["verdict"] == "missed" and code == 1


@pytest.mark.parametrize("setup, message", [
    ("one_tlog", "one tlog"),
    ("not_a_tlog", "not a tlog"),
    ("bad_expected", "colour: unknown key"),
    ("bad_expected_value", "conflict = 'yes': must be true or false"),
    ("no_tlogs", "no tlogs under"),
    ("missing", "not a folder"),
])
def test_bad_input_exits_2_with_one_clear_line(tmp_path, capsys, setup, message):
    folder = tmp_path / "enc"
    if setup != "missing":
        folder.mkdir()
    good = flight(tmp_path / "good.tlog", T0, line((0, 0, 10), (10, 0, 10), 5), 5)
    if setup in ("one_tlog", "not_a_tlog", "bad_expected", "bad_expected_value"):
        (folder / "alpha.tlog").write_bytes(good.read_bytes())
    if setup != "one_tlog" and setup not in ("no_tlogs", "missing"):
        (folder / "bravo.tlog").write_bytes(
            b"not a tlog at all" if setup == "not_a_tlog" else good.read_bytes())
    if setup == "bad_expected":
        (folder / "expected.toml").write_text("colour = 'red'\n")
    if setup == "bad_expected_value":
        (folder / "expected.toml").write_text("conflict = 'yes'\n")
    code, out, err = run(capsys, folder)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and message in err, err


def test_folders_of_encounters_are_found_recursively(tmp_path, capsys):
    encounter(tmp_path / "site" / "monday" / "one", line((-60, 0, 10), (60, 0, 10), 24),
              line((60, 1, 10), (-60, 1, 10), 24))
    encounter(tmp_path / "site" / "tuesday", line((-60, 0, 10), (60, 0, 10), 24),
              line((60, 20, 10), (-60, 20, 10), 24))
    code, out, _ = run(capsys, tmp_path / "site", "--json")
    pairs, summary = lines(out)
    assert [Path(p["encounter"]).name for p in pairs] == ["one", "tuesday"]
    assert summary["encounters"] == 2 and code == 0


def test_a_sweep_runs_every_combination_on_two_cores_and_plots(tmp_path):
    plot = tmp_path / "sweep.png"
    proc = subprocess.run(
        [sys.executable, "-m", "daemon.cli", "evaluate", str(RECORDED / "head_on"),
         str(RECORDED / "parallel_15m"), "--sweep", "lookahead_s=6,10",
         "--sweep", "interval_s=0.25,0.5", "--jobs", "2", "--json", "--plot", str(plot)],
        capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr
    rows = [json.loads(line) for line in proc.stdout.splitlines()]
    assert [(r["setting"]["model.lookahead_s"], r["setting"]["scan.interval_s"])
            for r in rows] == [(6.0, 0.25), (6.0, 0.5), (10.0, 0.25), (10.0, 0.5)]
    for r in rows:
        assert r["hit"] == 1 and r["quiet"] == 1 and r["passed"]
    # A longer look-ahead warns earlier.
    assert rows[2]["warning_lead_median_s"] > rows[0]["warning_lead_median_s"]
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_sweep_of_an_unknown_key_or_bad_value_names_it(capsys):
    for sweep, message in (("colour=1,2", "--sweep colour: no such key"),
                           ("lookahead_s=0.1", "[model] lookahead_s = 0.1"),
                           ("velocity=psychic", "[tracker] velocity = 'psychic'")):
        code, _, err = run(capsys, RECORDED / "head_on", "--sweep", sweep)
        assert code == 2 and message in err, err


def test_evaluate_over_two_processes_prints_what_one_prints_in_the_same_order():
    """--jobs spreads the encounters over processes (it was read only with --sweep)."""
    folders = [str(RECORDED / n) for n in ("head_on", "stop_short_8m", "crossing_vsep10")]
    one = subprocess.run([sys.executable, "-m", "daemon.cli", "evaluate", "--json", "--jobs",
                          "1", *folders], capture_output=True, text=True, cwd=ROOT, timeout=120)
    two = subprocess.run([sys.executable, "-m", "daemon.cli", "evaluate", "--json", "--jobs",
                          "2", *folders], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert one.returncode == two.returncode == 0, one.stderr + two.stderr
    assert len(one.stdout.splitlines()) == 4 and one.stdout == two.stdout
