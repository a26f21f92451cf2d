"""``python -m stereorig.cli``, as the single-module command line allowed."""

from stereorig.cli import main

raise SystemExit(main())
