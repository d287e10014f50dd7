"""``python -m analytic_planner`` runs the ``sawyer-grasp`` command line."""

import sys

from analytic_planner.cli import main

sys.exit(main())
