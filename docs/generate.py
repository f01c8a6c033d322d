"""Write the generated reference pages from the code they describe:

    python docs/generate.py

tests/test_docs.py fails when a committed page is not what this writes."""

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS.parent))

from daemon import cli, config  # noqa: E402

PAGES = {
    "reference/configuration.md": config.reference_markdown,
    "reference/cli.md": cli.reference_markdown,
}

if __name__ == "__main__":
    for name, render in PAGES.items():
        (DOCS / name).write_text(render())
        print(f"wrote docs/{name}")
