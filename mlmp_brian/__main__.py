"""``python -m mlmp_brian`` is the ``mlmp`` command."""
import sys

from mlmp_brian.cli import main

sys.exit(main())
