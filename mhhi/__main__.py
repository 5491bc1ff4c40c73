"""``python -m mhhi`` runs the command line."""
import sys

from mhhi.app.cli import main

sys.exit(main())
