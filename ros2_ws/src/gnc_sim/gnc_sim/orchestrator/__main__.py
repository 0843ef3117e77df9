"""``python -m gnc_sim.orchestrator run ...`` (what ``./gnc run`` calls)."""

import sys

from .cli import main

sys.exit(main())
