"""Replay output is pinned, byte for byte, for every recorded encounter and for an
afternoon of ten flights (reboots between them), with the paper's constant-velocity
model: the speed work of the tlog reader and the scan loop must not change a single
event or number. (The default model's replays are checked for determinism and
outcome in test_replay_motion.py.) Regenerate the gold
files only for a deliberate change of behaviour:

    python tests/test_replay_golden.py --regenerate
"""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tests.afternoon import afternoon  # noqa: E402

RECORDED = ROOT / "sitl_scenarios" / "recorded"
GOLDEN = ROOT / "tests" / "golden"
CV_CONFIG = ROOT / "tests" / "data" / "constant_velocity.toml"  # the paper's model, pinned
FOLDERS = sorted(p.name for p in RECORDED.iterdir() if (p / "drone1.tlog").exists())


def replay_output(tlogs) -> str:
    argv = [sys.executable, "-m", "daemon.cli", "replay", "--json", "--config", str(CV_CONFIG),
            *(f"drone{i + 1}={path}" for i, path in enumerate(tlogs))]
    proc = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def afternoon_pair(tmp: Path):
    source = RECORDED / "a_head_on_same_alt"
    return [afternoon(source / f"drone{i}.tlog", tmp / f"drone{i}.tlog", 10) for i in (1, 2)]


@pytest.mark.parametrize("name", FOLDERS)
def test_replay_of_a_recorded_encounter_is_unchanged(name):
    folder = RECORDED / name
    out = replay_output([folder / "drone1.tlog", folder / "drone2.tlog"])
    assert out == (GOLDEN / f"{name}.jsonl").read_text()


def test_replay_of_an_afternoon_with_reboots_is_unchanged(tmp_path):
    out = replay_output(afternoon_pair(tmp_path))
    assert out == (GOLDEN / "afternoon_a_head_on_same_alt.jsonl").read_text()


if __name__ == "__main__" and "--regenerate" in sys.argv:
    import tempfile

    for name in FOLDERS:
        folder = RECORDED / name
        (GOLDEN / f"{name}.jsonl").write_text(
            replay_output([folder / "drone1.tlog", folder / "drone2.tlog"]))
    with tempfile.TemporaryDirectory() as tmp:
        (GOLDEN / "afternoon_a_head_on_same_alt.jsonl").write_text(
            replay_output(afternoon_pair(Path(tmp))))
