"""``python -m mlmp_brian`` is the ``mlmp`` command."""
import sys

from mlmp_brian.cli import entry

sys.exit(entry())
