"""The ``adpilot`` command line. ``main(argv) -> int`` so that tests call it directly.

One module per command (``adpilot.cli.ship``, ``.simulate``, ``.sweep``, ...), each with its
``cmd_*`` function and a ``register(sub)`` that adds its sub-parser; :mod:`.common` holds what they
share. Bad arguments and bad files print one line (``adpilot: error: …``) to stderr and return 2,
without a traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from .. import __version__
from ..errors import ConfigError, RunAbortedError
from . import (
    adapt,
    autopilot,
    benchmark,
    bound,
    learning,
    limit,
    reproduce,
    ship,
    sil,
    simulate,
    sweep,
    train,
    train_policy,
    trials,
    tune,
)
from .common import _Parser, _UsageError, short_text

__all__ = ["COMMANDS", "build_parser", "main"]

#: The sub-commands, in the order ``adpilot --help`` lists them.
COMMANDS = (
    ship,
    trials,
    simulate,
    reproduce,
    benchmark,
    sweep,
    train,
    train_policy,
    learning,
    adapt,
    bound,
    limit,
    tune,
    sil,
    autopilot,
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser: each command module registers its sub-command."""
    p = _Parser(prog="adpilot", description="Learning-based heading control of surface vessels.")
    p.add_argument("--version", action="version", version=f"adpilot {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)
    sub.required = True
    for mod in COMMANDS:
        mod.register(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point. Returns the exit status (0 ok, 2 bad input)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = None
    try:
        args = parser.parse_args(argv)
        return int(args.func(args) or 0)
    except _UsageError as exc:
        print(f"adpilot: error: {exc}", file=sys.stderr)
        return 2
    except ConfigError as exc:
        flags = getattr(args, "flags", None) or {}
        if exc.field in flags:
            exc = ConfigError(flags[exc.field], exc.value, exc.allowed)
        print(f"adpilot: error: {short_text(str(exc))}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. --out names a file, or a folder that cannot be written
        where = f" {short_text(str(exc.filename))}" if getattr(exc, "filename", None) else ""
        print(f"adpilot: error: cannot read or write{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("adpilot: interrupted (finished runs are kept; run again to resume)", file=sys.stderr)
        return 130
    except RunAbortedError as exc:
        print(f"adpilot: error: {short_text(str(exc))}", file=sys.stderr)
        return 1
    except MemoryError:
        print("adpilot: error: out of memory (finished runs are kept; try a smaller run)", file=sys.stderr)
        return 1
    except Exception as exc:  # never a traceback: one line, and how to get the details
        if os.environ.get("ADPILOT_DEBUG"):
            raise
        print(
            f"adpilot: internal error: {type(exc).__name__}: {short_text(str(exc), 200)} "
            "(please report it; ADPILOT_DEBUG=1 shows the traceback)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
