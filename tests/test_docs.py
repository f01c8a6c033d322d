"""The front door and the manual: README.md stays short, every link in it and in docs/
resolves, and the generated reference pages are what the code generates now."""

import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "docs"))

import generate  # noqa: E402  (docs/generate.py)

PAGES = [ROOT / "README.md", ROOT / "SECURITY.md", *sorted((ROOT / "docs").rglob("*.md"))]
LINK = re.compile(r"\]\(([^)\s]+)\)")


def anchors(path: Path) -> set[str]:
    """GitHub's heading anchors of a Markdown file."""
    out = set()
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            text = line.lstrip("#").strip().lower()
            out.add(re.sub(r"[^\w\- ]", "", text).replace(" ", "-"))
    return out


def test_readme_is_a_short_front_door():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 200


def broken_links(page: Path) -> list[str]:
    """The links of a Markdown page to files (and headings) that do not exist."""
    broken = []
    for target in LINK.findall(page.read_text()):
        if re.match(r"[a-z]+:", target):
            continue  # an address outside the repository
        path, _, anchor = target.partition("#")
        resolved = (page.parent / path).resolve() if path else page
        if not resolved.exists():
            broken.append(target)
        elif anchor and resolved.suffix == ".md" and anchor not in anchors(resolved):
            broken.append(target)
    return broken


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_link_resolves(page):
    assert broken_links(page) == []


def test_the_link_checker_finds_a_broken_file_and_a_broken_heading(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("# Here\n[there](missing.md) [here](page.md#here) [nowhere](page.md#gone) "
                    "[web](https://example.org)\n")
    assert broken_links(page) == ["missing.md", "page.md#gone"]


@pytest.mark.parametrize("name", sorted(generate.PAGES))
def test_generated_reference_pages_are_current(name):
    if name == "reference/cli.md" and sys.version_info[:2] != (3, 11):
        pytest.skip("argparse lays out --help differently by Python version; the page is "
                    "generated with 3.11 (CI's)")
    committed = (ROOT / "docs" / name).read_text()
    assert committed == generate.PAGES[name](), (
        f"docs/{name} is out of date: run python docs/generate.py")


@pytest.mark.parametrize("name", sorted(generate.PAGES))
def test_generated_pages_name_the_command_that_regenerates_them(name):
    """The configuration reference said `python -m daemon.config`, which does nothing."""
    said = re.search(r"by `python ([^`]+)`", (ROOT / "docs" / name).read_text())
    assert said is not None and (ROOT / said.group(1)).is_file()
    assert Path(said.group(1)) == Path("docs/generate.py")


def test_the_example_configuration_shows_every_key():
    import dataclasses

    from daemon.config import SECTIONS, DroneConfig

    example = (ROOT / "configs" / "uav-stca.example.toml").read_text()
    missing = [f"{section}.{f.name}" for section, cls in [*SECTIONS.items(),
                                                          ("drones", DroneConfig)]
               for f in dataclasses.fields(cls) if not re.search(rf"\b{f.name}\b", example)]
    assert not missing
