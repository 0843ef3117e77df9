"""The smooth multi-impulse reference of Section 3 in one import: the trajectory and its design.

The pieces live in modules that never import this one, so the import graph is acyclic:
``trajectory`` (``SmoothReference``, ``ReferenceRefused``, the floor and coplanarity checks) <-
``design`` (``design_reference``: least Delta v for a fixed transfer time, (14)-(16)) <-
``online`` (``design_online``: least Delta v up to a max transfer time, any phase, small plane offsets).
This module only re-exports them for callers (nodes, tools, tests) that want one name.
"""

from __future__ import annotations

from .design import ReferenceDesignError, design_reference
from .online import OnlineDesign, ScanPoint, design_online
from .trajectory import (COPLANAR_TOLERANCE_RAD, DEFAULT_FLOOR_ALTITUDE_M, EQUATORIAL_RADIUS_M, ImpulseSchedule,
                         ReferenceRefused, SmoothReference, check_coplanar)

__all__ = ['COPLANAR_TOLERANCE_RAD', 'DEFAULT_FLOOR_ALTITUDE_M', 'EQUATORIAL_RADIUS_M', 'ImpulseSchedule',
           'OnlineDesign', 'ReferenceDesignError', 'ReferenceRefused', 'ScanPoint', 'SmoothReference', 'check_coplanar',
           'design_online', 'design_reference']
