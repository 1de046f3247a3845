"""Entry point for ``python -m tpslice``."""

from tpslice.cli import main

raise SystemExit(main())
