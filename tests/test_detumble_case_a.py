"""The paper's cases A and A* (Sec. IV.A): minutes-long batch simulations, in a file of their own so
that ``./gnc test`` runs them beside test_detumble_simulate.py (a worker takes a file at a time).
GNC_QUICK=1 skips them in a development loop."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gnc_core.attitude import field
from gnc_core.attitude import quaternion as quat
from gnc_core.detumble import metrics, paper_cases

from _detumble_runs import LONG, run

pytestmark = pytest.mark.heavy


@LONG
def test_case_a_needs_more_than_five_orbits():
    result = run(paper_cases.case_a(5.05))
    assert np.isnan(result.tF_orbits[0])  # not at rest after 5.05 orbits


@LONG
def test_case_a_star_ends_in_a_pure_spin_about_e2_at_the_predicted_rate():
    # Paper: with Omega = 0 the spacecraft ends spinning about e2 (max inertia) at J2 w2 = b_hat^T (I w0)
    # (b fixed in inertial space, h . b_hat conserved). Prediction computed here with scipy's rotation:
    # errata say ~0.83 rad/s (the paper prints 0.41). Ours: |w| within 1e-4 of it after 4 orbits,
    # the transverse rate decaying orbit after orbit (2.8 % of w2 after 4 orbits).
    result = run(paper_cases.case_a_star(4.0), record_interval=paper_cases.PERIOD)
    b_orbit = field.field_orbit_frame(0.0, paper_cases.RADIUS, 0.0, paper_cases.INCLINATION_A, 0.0, 0.0, 0.0,
                                      field.PAPER_DIPOLE)
    b_hat = Rotation.from_quat(quat.normalize(paper_cases.Q0_AB)).inv().apply(b_orbit / np.linalg.norm(b_orbit))
    predicted = b_hat @ (paper_cases.MOMENTS * paper_cases.OMEGA0_AB) / paper_cases.MOMENTS[1]
    assert predicted == pytest.approx(0.83, abs=0.01)
    omega = result.final_omega_body[0]
    assert np.linalg.norm(omega) == pytest.approx(abs(predicted), rel=1e-3)
    transverse = np.hypot(result.history['omega'][0][:, 0], result.history['omega'][0][:, 2])
    assert np.all(np.diff(transverse[1:]) < 0.0)
    assert transverse[-1] < 0.05 * abs(omega[1])
    # Errata: w ends parallel to b (alpha -> 0), not antiparallel as the paper's Fig. 5 reading says:
    # h . b_hat > 0 is conserved. Alpha from the final attitude and the frozen field.
    b_final = quat.rotate(result.final_quaternion[0], b_orbit)
    assert metrics.rate_field_angle(omega, b_final) < 0.05
