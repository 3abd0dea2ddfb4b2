"""``python -m physzeros`` runs the command line."""

import sys

from physzeros.cli import main

sys.exit(main())
