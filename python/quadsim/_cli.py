"""The ``quadsim`` console script: the command line of the Rust crate ``quadsim-cli``, every
subcommand, inside the Python package (so ``pip install`` is enough to have it)."""

import sys


def main() -> None:
    """Run ``quadsim`` with this process's arguments and exit with its code."""
    from ._quadsim import _cli

    sys.stdout.flush()
    sys.exit(_cli(["quadsim", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
