"""`python -m mpisph`: see `mpisph.app.cli`."""
import sys

from .app.cli import main

sys.exit(main())
