"""``python -m aas_plan``: the ``aas-plan`` command line."""

import sys

from aas_plan.cli import main

sys.exit(main())
