"""Entry point of the desktop bundle: no arguments opens the window; subcommands are the CLI."""

import sys

from stereorig.cli import main

if __name__ == "__main__":
    sys.exit(main())
