"""``python -m prbcas.cli ...``: the ``prbcas`` command (:func:`prbcas.cli.main`)."""

import sys

from prbcas.cli import main

sys.exit(main())
