"""``python -m sawyer_grasp_cli`` runs the ``sawyer-grasp`` command line."""

import sys

from sawyer_grasp_cli import main

sys.exit(main())
