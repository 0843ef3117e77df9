"""What the attitude plant node needs beyond the physics (plain numpy, no rclpy): which states
need a command, and the check of an incoming command. The physics (rigid body, field, the
single-spacecraft plant the node advances, its orbit configuration) is
:mod:`gnc_core.attitude.plant`.
"""

from __future__ import annotations

import numpy as np

from gnc_core.detumble import laws


def is_control_instant(t_ns: int, control_period_ns: int) -> bool:
    """True when the controller answers the state stamped t_ns: every state if the period is 0,
    else the states at whole multiples of the period in sim time (t = k * period)."""
    return control_period_ns <= 0 or t_ns % control_period_ns == 0


def safe_dipole(dipole, max_dipole: float, mode: str = 'clip'):
    """(dipole to apply (3,), rejected, saturated axes (3,)) for an incoming command.

    NaN/inf: rejected, zero dipole. Over the coil limit: saturated per ``mode`` (``clip``: each
    coil on its own, as real coils saturate; ``scale``: direction kept). ``gnc_core``'s
    ``laws.safe_command`` does the work.
    """
    applied, rejected, saturated = laws.safe_command(np.asarray(dipole, dtype=float), max_dipole, mode)
    return applied, bool(rejected), saturated
