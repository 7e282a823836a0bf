"""Command-line front end (thin): parses arguments, calls the library, writes files, maps errors to exit codes.

Exit codes: 0 success, 2 user error (bad input), 3 solver failure, 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import bistiff

__all__ = ["main"]


class UserError(Exception):
    """Bad input: reported as one line on stderr, exit code 2."""


def _describe(args) -> int:
    from bistiff.experiments.describe import describe_paper_model

    out = Path(args.out)
    info = describe_paper_model()
    out.mkdir(parents=True, exist_ok=True)
    path = out / "model.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(info, indent=2))
    tmp.replace(path)
    print(f"wrote {path}")
    return 0


def _reproduce(args) -> int:
    from bistiff.experiments.reproduce import reproduce

    return reproduce(args.what, Path(args.out), quick=args.quick)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="bistiff", description=bistiff.__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"bistiff {bistiff.__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    d = sub.add_parser("describe", help="write the paper model's parameters, modes and constraint matrices")
    d.add_argument("--out", default="runs", help="output folder (default: runs)")
    d.set_defaults(func=_describe)

    r = sub.add_parser("reproduce", help="reproduce the paper's simulations")
    r.add_argument("what", nargs="?", default="all", choices=["all", "sim1", "sim2", "sim3"])
    r.add_argument("--out", default="runs", help="output folder (default: runs)")
    r.add_argument("--quick", action="store_true", help="coarse grids, for smoke tests")
    r.set_defaults(func=_reproduce)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("bistiff: interrupted; no partial results were kept", file=sys.stderr)
        return 130
    except (UserError, ValueError, OSError) as exc:
        if args.debug:
            raise
        print(f"bistiff: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
