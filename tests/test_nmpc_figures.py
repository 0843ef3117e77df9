"""The rendezvous figures' bookkeeping (no ROS): the paper's Table 2 as printed, command kinds, and the
Table 2 comparison that pairs each flown coast with the reference's orbit."""

from __future__ import annotations

import pytest

from gnc_core.guidance import table1
from nmpc_guidance import figures


def test_the_papers_table2_sums_as_the_errata_say():
    # Errata: Table 2's T_i sum to 7266.3 s (t_N = 7266.4 s); its sum |dv| exceeds Table 1's by 0.473 km/s
    # while the text says 0.468. The tolerances are the tables' printed rounding (0.1 s, 1 m/s).
    assert sum(table1.TABLE2_T_S) == pytest.approx(7266.3, abs=0.05)
    assert abs(sum(table1.TABLE2_T_S) - table1.TABLE2_TN_S) < 0.15
    excess = sum(table1.TABLE2_DV_KMS) - sum(table1.TABLE1_DV_KMS)
    assert excess == pytest.approx(0.473, abs=5e-4)
    assert abs(excess - table1.TABLE2_OVERHEAD_TEXT_KMS) > 0.004      # the text's figure is not the table's


def test_command_kinds_follow_algorithm_1_and_name_the_midcourse_burns():
    assert figures._kinds([1, 2, 3, 4, 5], 5) == ['tracking'] * 3 + ['final', 'match']
    assert figures._kinds([1, 2, 3, 4, 4, 4, 5], 5) == ['tracking'] * 3 + ['final', 'midcourse', 'midcourse', 'match']
    assert figures._reference_partner(['tracking', 'final', 'midcourse', 'match']) == [0, 1, None, 2]


def _row(orbit, ended_by, a_km=7000.0, t_s=100.0, dv=10.0):
    return dict(orbit=orbit, a_m=a_km * 1e3, e=0.01, argp_deg=-5.0, omega_paper_deg=5.0, T_s=t_s, delta_v_mps=dv,
                ended_by=ended_by)


def test_table2_pairs_the_parts_of_a_split_last_orbit_with_the_references_last_orbit():
    flown = [_row(1, 'tracking'), _row(2, 'final'), _row(3, 'midcourse'), _row(4, 'match'),
             _row(5, None, t_s=None, dv=None)]
    assert figures._pair_with_reference(flown) == [0, 1, 2, 2, 3]
    reference = [dict(orbit=i + 1, a_m=6900e3 + i, e=0.02, omega_paper_deg=1.0, T_s=200.0 if i < 3 else None,
                      delta_v_mps=20.0 if i < 3 else None) for i in range(4)]
    lines = figures.table2_markdown(flown, reference).splitlines()
    assert len(lines) == 2 + len(flown) + 1
    midcourse, match = lines[4], lines[5]
    # the mid-course coast shows no reference or paper T_i / dv_i: those belong to the orbit's last part
    assert midcourse.endswith('| 100.0 / - / - | 0.010 / - / - |'), midcourse
    assert match.endswith(f'| 100.0 / 200.0 / {table1.TABLE2_T_S[2]:.1f} | 0.010 / 0.020 / '
                          f'{table1.TABLE2_DV_KMS[2]:.3f} |'), match
    assert lines[-1].endswith(f'| 0.040 / 0.060 / {sum(table1.TABLE2_DV_KMS):.3f} |')
