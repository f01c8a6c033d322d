"""The systemd unit and the Dockerfile that ship with uav-stca."""

import configparser
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
UNIT = ROOT / "configs" / "uav-stca.service"


def unit_service_section() -> dict:
    parser = configparser.ConfigParser(strict=False, interpolation=None)
    parser.optionxform = str
    parser.read_string(UNIT.read_text())
    return dict(parser["Service"])


def test_unit_is_a_notify_service_with_watchdog_restart_and_no_root():
    service = unit_service_section()
    assert service["Type"] == "notify"
    assert service["Restart"] == "on-failure"
    assert float(service["WatchdogSec"]) > 0
    assert service["DynamicUser"] == "yes"
    assert service["ProtectSystem"] == "strict"
    assert "--no-dashboard" in service["ExecStart"] and " run " in service["ExecStart"]


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="no systemd-analyze")
def test_unit_hardening_scores_ok_in_systemd_analyze(tmp_path):
    unit = tmp_path / "uav-stca.service"
    unit.write_text(UNIT.read_text())
    out = subprocess.run(["systemd-analyze", "security", "--offline=true", str(unit)],
                         capture_output=True, text=True, cwd=tmp_path)
    match = re.search(r"Overall exposure level for \S+: ([0-9.]+)", out.stdout)
    if match is None:
        pytest.skip(f"systemd-analyze security --offline not supported: {out.stderr[:200]}")
    assert float(match.group(1)) <= 2.0, out.stdout[-2000:]


def test_dockerfile_runs_as_a_numeric_non_root_user():
    text = (ROOT / "Dockerfile").read_text()
    users = re.findall(r"^USER\s+(\S+)", text, re.M)
    assert users and users[-1].split(":")[0] not in ("0", "root")
    assert "--network host" in text


def test_the_product_imports_neither_its_test_scenarios_nor_alerts_anything_of_daemon():
    # The demo used to play its tlogs with sitl_scenarios' player, and alerts/ took its
    # settings types from daemon.config while daemon/ imports alerts/.
    code = ("import importlib, pkgutil, sys, daemon, alerts\n"
            "for pkg in (daemon, alerts):\n"
            "    for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.'):\n"
            "        importlib.import_module(m.name)\n"
            "assert not [m for m in sys.modules if m.startswith('sitl_scenarios')], sys.modules\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT, timeout=60)
    code = ("import sys, alerts.engine, alerts.operator, alerts.geometry\n"
            "assert not [m for m in sys.modules if m.startswith('daemon')]\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT, timeout=60)


def test_constraints_pin_every_dependency_the_project_declares():
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    declared = list(project["dependencies"])
    for extra in project["optional-dependencies"].values():
        declared += extra
    pinned = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if line and not line.startswith("#"):
            name, _, version = line.partition("==")
            pinned[name.lower().replace("_", "-")] = version
    missing = []
    for requirement in declared:
        name = re.split(r"[<>=!~; \[]", requirement, maxsplit=1)[0].lower().replace("_", "-")
        if "python_version < '3.11'" in requirement:
            continue  # tomli: never installed on the Python the constraints were made with
        if not pinned.get(name):
            missing.append(name)
    assert not missing, f"not pinned in constraints.txt: {missing}"
    major, minor = map(int, pinned["pymavlink"].split(".")[:2])
    assert (major, minor) < (2, 5)  # within pyproject's bound, which the canaries guard


def test_python_daemon_installed_over_uav_stca_gives_one_clear_line_and_exit_2(tmp_path):
    # python-daemon's files land in the same daemon/ folder and its __init__.py wins.
    shutil.copytree(ROOT / "daemon", tmp_path / "daemon",
                    ignore=shutil.ignore_patterns("__pycache__", "data"))
    (tmp_path / "daemon" / "__init__.py").write_text(
        '"""Library to implement a well-behaved Unix daemon process."""\n'
        "from .daemon import DaemonContext\n")
    (tmp_path / "daemon" / "daemon.py").write_text("class DaemonContext:\n    pass\n")
    for argv in (["-m", "daemon.cli", "--version"], ["-m", "daemon", "demo"]):
        proc = subprocess.run([sys.executable, *argv], capture_output=True, text=True,
                              cwd=tmp_path, env={"PYTHONPATH": str(tmp_path)}, timeout=60)
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and "is not uav-stca's" in lines[0], proc.stderr


def test_the_public_model_imports_and_old_module_paths_are_gone():
    """daemon.em is the model's public face; the modules that moved into subpackages in the
    first redesign no longer import under their old names (the alias hook is gone: nobody
    imported them, and it ran at every start)."""
    code = ("import importlib, sys\n"
            "import daemon.em, daemon.model.em\n"
            "assert daemon.em.predict is daemon.model.em.predict\n"
            "assert daemon.em.__all__ == ['Cylinder', 'Ellipsoid', 'Margins', 'Prediction', "
            "'predict', 'predict_pairs']\n"
            "for old in ('daemon.replay', 'daemon.tracker', 'daemon.links'):\n"
            "    try:\n"
            "        importlib.import_module(old)\n"
            "    except ModuleNotFoundError:\n"
            "        continue\n"
            "    raise SystemExit(old + ' still imports')\n"
            "assert not [f for f in sys.meta_path if 'Moved' in type(f).__name__]\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT, timeout=60)


@pytest.mark.slow
def test_the_wheel_carries_every_package_and_the_demo_data(tmp_path):
    # Packages are found (pyproject packages.find), not listed by hand: a new subpackage
    # cannot be left out of the wheel silently.
    import zipfile

    source = tmp_path / "src"  # a clean copy: a build/ left in the checkout would hide a gap
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(
        ".git", "build", "dist", "*.egg-info", "__pycache__", ".venv", "recorded", "golden"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                    str(tmp_path), str(source)], check=True, timeout=300, capture_output=True)
    (wheel,) = tmp_path.glob("uav_stca-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    packages = sorted(str(p.parent.relative_to(ROOT)) for top in ("daemon", "alerts",
                                                                  "sitl_scenarios")
                      for p in (ROOT / top).rglob("__init__.py"))
    missing = [p for p in packages if f"{p}/__init__.py" not in names]
    assert not missing, missing
    assert any(n.startswith("daemon/offline/data/demo_head_on/") and n.endswith(".tlog")
               for n in names)
