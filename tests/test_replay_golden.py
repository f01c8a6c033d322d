"""Replay output is pinned, byte for byte, for every recorded encounter and for an
afternoon of ten flights (reboots between them), once per configuration: the paper's
constant-velocity model and the built-in default (manoeuvre+intent). Each
configuration has its own folder of gold files under tests/golden/. The speed work
of the tlog reader and the scan loop, and any restructuring, must not change a single
event or number. Regenerate the gold files only for a deliberate change of behaviour:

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
# Folder under GOLDEN -> the --config given to replay (None: the built-in default).
CONFIGS = {
    "constant_velocity": ROOT / "tests" / "data" / "constant_velocity.toml",
    "default": None,
}
FOLDERS = sorted(p.name for p in RECORDED.iterdir()  # the pairs (zone recordings: one drone)
                 if (p / "drone1.tlog").exists() and (p / "drone2.tlog").exists())


def replay_output(tlogs, config: Path | None) -> str:
    argv = [sys.executable, "-m", "daemon.cli", "replay", "--json",
            *(["--config", str(config)] if config else []),
            *(f"drone{i + 1}={path}" for i, path in enumerate(tlogs))]
    proc = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def afternoon_pair(tmp: Path):
    source = RECORDED / "a_head_on_same_alt"
    return [afternoon(source / f"drone{i}.tlog", tmp / f"drone{i}.tlog", 10) for i in (1, 2)]


@pytest.mark.parametrize("config", sorted(CONFIGS))
@pytest.mark.parametrize("name", FOLDERS)
def test_replay_of_a_recorded_encounter_is_unchanged(name, config):
    folder = RECORDED / name
    out = replay_output([folder / "drone1.tlog", folder / "drone2.tlog"], CONFIGS[config])
    assert out == (GOLDEN / config / f"{name}.jsonl").read_text()


@pytest.mark.slow
@pytest.mark.parametrize("config", sorted(CONFIGS))
def test_replay_of_an_afternoon_with_reboots_is_unchanged(tmp_path, config):
    out = replay_output(afternoon_pair(tmp_path), CONFIGS[config])
    assert out == (GOLDEN / config / "afternoon_a_head_on_same_alt.jsonl").read_text()


if __name__ == "__main__" and "--regenerate" in sys.argv:
    import tempfile

    for config, path in CONFIGS.items():
        (GOLDEN / config).mkdir(parents=True, exist_ok=True)
        for name in FOLDERS:
            folder = RECORDED / name
            (GOLDEN / config / f"{name}.jsonl").write_text(
                replay_output([folder / "drone1.tlog", folder / "drone2.tlog"], path))
        with tempfile.TemporaryDirectory() as tmp:
            (GOLDEN / config / "afternoon_a_head_on_same_alt.jsonl").write_text(
                replay_output(afternoon_pair(Path(tmp)), path))
