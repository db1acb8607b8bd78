"""The ``mofql`` command's entry point: the command line, with a Ctrl-C that comes while
Python is still importing it (numpy, numba, gymnasium: up to a second or more) ending in one
line and exit status 130, as it does once a command runs. It is a module of its own, outside
the package, because importing anything inside ``mofql`` imports the package first."""

from __future__ import annotations

import sys


def main() -> int:
    try:
        from mofql.cli import main as run

        return run()
    except KeyboardInterrupt:
        # Before a command had started (importing, parsing the flags): nothing was written.
        print("mofql: interrupted while starting; nothing was done", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
