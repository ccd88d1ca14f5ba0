"""`python -m srl ...` (and the `srl-sweep` script this package installs): srl's command line,
the same code as the Rust binary, e.g. `python -m srl sweeps/epsilon.toml`."""

import sys

from ._srl import main as _main


def main() -> None:
    sys.exit(_main(["srl-sweep", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
