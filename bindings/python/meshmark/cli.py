"""The `meshmark` console script: the C++ command-line program (linked into
the extension, so it is the same program as build/bin/meshmark) plus the
Python-only subcommand `embed-dir`."""

from __future__ import annotations

import sys
from typing import Optional, Sequence

_EXTRA_HELP = (
    "\nPython package subcommand:\n"
    "  meshmark embed-dir SRC DST [--record-dir R] [--jobs N] [--bits B | --nbits N] [--seed S]\n"
    "      mark a folder tree of models in parallel, resumably (meshmark embed-dir --help)\n"
)


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] == "embed-dir":
        from .batch import cli

        return cli(args[1:])
    from . import _core

    if not getattr(_core, "HAVE_CLI", False):
        print("meshmark: error: this build of the Python package has no command-line program", file=sys.stderr)
        return 2
    sys.stdout.flush()
    sys.stderr.flush()
    rc = int(_core.cli_main(["meshmark", *args]))
    if args and args[0] in ("-h", "--help", "help"):
        sys.stdout.write(_EXTRA_HELP)
        sys.stdout.flush()
    return rc


if __name__ == "__main__":
    sys.exit(main())
