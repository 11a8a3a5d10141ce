"""`python -m mpisph`: see `mpisph.cli`."""
import sys

from .cli import main

sys.exit(main())
