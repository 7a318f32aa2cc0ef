"""``python -m synth``: the command line of :mod:`synth.cli`, the same as the ``synth`` command and its exit status."""

import sys

from synth.cli import main

sys.exit(main())
