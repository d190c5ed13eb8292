"""The `amd` command line: one console script with a subcommand per job.

Each subcommand lives in `amd_core.commands.<name>` and exposes `register(subparsers)`, which
adds its parser and sets `func` to a callable taking the parsed arguments and returning an
exit code. Modules are imported only when present so the dispatcher never needs editing when
a subcommand is added.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from amd_core.errors import AmdError

SUBCOMMANDS = ("data", "convert", "train", "generate", "eval")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="amd", description="AMD Studio: data, conversion, training, generation, evaluation."
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"amd_core.commands.{name}")
        except ModuleNotFoundError as error:
            if error.name == f"amd_core.commands.{name}":
                continue
            raise
        module.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except AmdError as error:
        # Users get the message, not a traceback: every AmdError says what was wrong and how to fix it.
        print(f"amd {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"amd {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
