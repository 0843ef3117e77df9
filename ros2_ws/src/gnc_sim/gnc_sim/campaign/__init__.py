"""Campaigns: many graph runs of a scenario over seeds and parameter sweeps, on Dask.

    ./gnc campaign demo --seeds 1-100 --sweep controller.gain=1.0e-4,2.0e-4 --out runs/c1

From Python::

    from gnc_sim.campaign import run_campaign
    document = run_campaign('demo', seeds=[1, 2, 3], sweeps=['controller.gain=1.0e-4,2.0e-4'],
                            out='/tmp/c1', workers=2)
    print(document['counts'], document['summary'])

See docs/campaigns.md. Importing this package imports neither rclpy nor Dask.
"""

from .campaign import run_campaign

__all__ = ['run_campaign']
