"""The `uav-stca` command line."""

from __future__ import annotations

import argparse
import sys

from daemon import __version__


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="uav-stca",
        description="Short-term conflict alert for drones: predicts conflicts between every "
        "pair of drones from their MAVLink telemetry and warns the operators.",
    )
    parser.add_argument("--version", action="version", version=f"uav-stca {__version__}")
    parser.add_subparsers(dest="command", metavar="COMMAND")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
