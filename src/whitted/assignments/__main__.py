"""``python -m whitted.assignments make|grade|sandbox ...``: the same as ``whitted assignment ...``."""

import argparse
import sys

from whitted.assignments.commands import register
from whitted.errors import InputError


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m whitted.assignments")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    register(sub)
    args = parser.parse_args(["assignment", *(sys.argv[1:] if argv is None else argv)])
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"whitted: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into e.g. head, which stopped reading
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
