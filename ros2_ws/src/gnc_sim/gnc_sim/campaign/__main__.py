"""``python -m gnc_sim.campaign`` (``./gnc campaign``)."""

import sys

from .cli import main

if __name__ == '__main__':     # the guard matters: Dask's worker processes are spawned and re-import __main__
    sys.exit(main())
