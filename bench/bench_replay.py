"""Replay speed, as whole processes, against pymavlink merely parsing the same files.

In one run, on this machine:

1. an afternoon of a site's flying: the recorded 2-minute SITL head-on encounter
   (sitl_scenarios/recorded/a_head_on_same_alt) repeated ten times per drone with
   shifted timestamps (each copy boots afresh: a reboot between flights), 20 minutes
   per tlog;
2. `uav-stca replay A B --json` of that pair (the default, intent-aware model, and the
   paper's constant-velocity model), against a pymavlink script that does nothing but
   `recv_match(type=[the messages the default model reads])` over the same two files;
3. `uav-stca evaluate sitl_scenarios/recorded --json`, the whole recorded corpus, with
   `--jobs 1` and `--jobs 2`.

Each command runs once per round, `--repeat` rounds, each round in another order; the
median wall time is shown and each ratio is the median of the rounds' own. Ratio > 1:
replay is faster than the parse alone.

    python bench/bench_replay.py [--repeat 5] [--copies 10]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tests.afternoon import afternoon  # noqa: E402

SOURCE = ROOT / "sitl_scenarios" / "recorded" / "a_head_on_same_alt"
TRACKER_MESSAGES = ["GLOBAL_POSITION_INT", "GPS_RAW_INT", "HEARTBEAT",  # + the intent ones:
                    "MISSION_CURRENT", "NAV_CONTROLLER_OUTPUT", "POSITION_TARGET_GLOBAL_INT"]
CV_CONFIG = ROOT / "tests" / "data" / "constant_velocity.toml"
PARSE_ONLY = f"""
import sys
from pymavlink import mavutil
for path in sys.argv[1:]:
    mlog = mavutil.mavlink_connection(path)
    while mlog.recv_match(type={TRACKER_MESSAGES!r}) is not None:
        pass
"""
def run_once(cmd: list[str], ok=(0,)) -> float:
    """Wall time (s) of running cmd to completion, output discarded (stderr too: replay
    logs its track losses there)."""
    start = time.perf_counter()
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    elapsed = time.perf_counter() - start
    if proc.returncode not in ok:
        raise SystemExit(f"{' '.join(cmd[:4])} ... exited {proc.returncode}")
    return elapsed


def in_rounds(cmds: dict[str, list[str]], rounds: int) -> list[dict[str, float]]:
    """Per round, every command's wall time, each round in another order: a machine that
    slows down during the run (shared cores, seen here) weighs on every command alike,
    and a ratio is taken within a round."""
    names = list(cmds)
    return [{n: run_once(cmds[n]) for n in names[r % len(names):] + names[:r % len(names)]}
            for r in range(rounds)]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--copies", type=int, default=10)
    args = parser.parse_args(argv)
    # Both sides from compiled bytecode, as pip installs a package (pymavlink's came so):
    # where PYTHONDONTWRITEBYTECODE is set (this machine's environment), a source tree's
    # modules would otherwise be compiled afresh at every start, 0.1-0.2 s of each replay.
    subprocess.run([sys.executable, "-m", "compileall", "-q", "daemon", "alerts"], cwd=ROOT,
                   check=True, stdout=subprocess.DEVNULL)
    with tempfile.TemporaryDirectory() as tmp:
        pair = [afternoon(SOURCE / f"drone{i}.tlog", Path(tmp) / f"drone{i}.tlog", args.copies)
                for i in (1, 2)]
        size_mb = sum(p.stat().st_size for p in pair) / 1e6
        replay = [sys.executable, "-m", "daemon.cli", "replay", "--json", *map(str, pair)]
        parse = [sys.executable, "-c", PARSE_ONLY, *map(str, pair)]
        rounds = in_rounds({"parse": parse, "replay": replay,
                            "cv": replay[:4] + ["--config", str(CV_CONFIG)] + replay[4:]},
                           args.repeat)
    t_parse, t_replay, t_replay_cv = (statistics.median(r[n] for r in rounds)
                                      for n in ("parse", "replay", "cv"))
    x_replay, x_cv = (statistics.median(r["parse"] / r[n] for r in rounds)
                      for n in ("replay", "cv"))
    corpus = ROOT / "sitl_scenarios" / "recorded"
    evaluate = [sys.executable, "-m", "daemon.cli", "evaluate", "--json", str(corpus)]
    jobs = [{1: run_once(evaluate + ["--jobs", "1"], ok=(0, 1)),  # 1: a late verdict
             2: run_once(evaluate + ["--jobs", "2"], ok=(0, 1))}
            for _ in range(max(1, args.repeat // 2))]
    t_evaluate, t_evaluate_2 = (statistics.median(r[k] for r in jobs) for k in (1, 2))
    x_jobs = statistics.median(r[1] / r[2] for r in jobs)
    corpus_mb = sum(p.stat().st_size for p in corpus.rglob("*.tlog")) / 1e6
    minutes = args.copies * 2
    print(f"{args.copies} flights, {minutes} minutes per drone, 2 tlogs, {size_mb:.1f} MB; "
          f"median of {args.repeat} rounds (ratios: the median of each round's)")
    print()
    print("| command | wall time | vs pymavlink parse |")
    print("|---|---:|---:|")
    print(f"| pymavlink `recv_match(type={TRACKER_MESSAGES})`, both files | {t_parse:.2f} s | "
          f"1.00 |")
    print(f"| `uav-stca replay --json`, both files | {t_replay:.2f} s | "
          f"{x_replay:.2f}x faster |")
    print(f"| ... with `motion = \"constant-velocity\"` | {t_replay_cv:.2f} s | "
          f"{x_cv:.2f}x faster |")
    print(f"| `uav-stca evaluate --json --jobs 1 sitl_scenarios/recorded` ({corpus_mb:.1f} MB "
          f"of tlogs) | {t_evaluate:.2f} s | |")
    print(f"| ... `--jobs 2` | {t_evaluate_2:.2f} s | {x_jobs:.2f}x `--jobs 1` |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
