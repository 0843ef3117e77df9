"""Monte Carlo study of the detumbling gain (gnc_core.detumble.montecarlo, tools/detumble_montecarlo.py):
the sampling's properties, determinism, a small study end to end, and the detumbling scenario files.

The long runs (1000 cases per gain, the scenarios through the graph) are not run here; see
docs/detumbling-results.md for their commands and figures.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from gnc_core.attitude import field as geomag
from gnc_core.detumble import montecarlo as mc
from gnc_core.detumble import paper_cases

ROOT = Path(__file__).resolve().parent.parent
N = 4000
SEED = 7


@pytest.fixture(scope='module')
def cases():
    return mc.sample_cases(N, SEED)


def test_angular_momentum_is_exact(cases):
    h = np.linalg.norm(cases.omega0 * paper_cases.MOMENTS, axis=1)
    np.testing.assert_allclose(h, 0.37, rtol=1e-14)
    # |w0| ~ 1 rad/s as the paper says (0.37 / J between 1.0 and 1.12 rad/s)
    rate = np.linalg.norm(cases.omega0, axis=1)
    assert np.all((rate >= 0.37 / 0.37 - 1e-12) & (rate <= 0.37 / 0.33 + 1e-12))


def test_rate_directions_uniform_on_sphere(cases):
    """Uniform on S^2 <=> each Cartesian component of the unit vector is uniform on [-1, 1]
    (Archimedes), and the azimuth about it uniform on [-pi, pi). Kolmogorov-Smirnov on the three
    components and the three azimuths: 6 tests at alpha = 1e-4 each, so a correct sampler fails
    with probability <= 6e-4 (Bonferroni). The seed is fixed, so the test is deterministic; the
    false-alarm rate says how unlucky a seed would have to be."""
    unit = cases.omega0 / np.linalg.norm(cases.omega0, axis=1, keepdims=True)
    alpha = 1e-4
    for axis in range(3):
        assert stats.kstest(unit[:, axis], stats.uniform(loc=-1, scale=2).cdf).pvalue > alpha
        a, b = unit[:, (axis + 1) % 3], unit[:, (axis + 2) % 3]
        assert stats.kstest(np.arctan2(b, a), stats.uniform(loc=-np.pi, scale=2 * np.pi).cdf).pvalue > alpha
    # and the mean direction is near 0: |mean| ~ sqrt(1/(3N)) per axis, 5 sigma bound
    assert np.all(np.abs(unit.mean(axis=0)) < 5 / math.sqrt(3 * N))


def test_rate_direction_test_has_power():
    """The same test rejects a non-uniform sampler (uniform in the cube, then normalised)."""
    rng = np.random.default_rng(1)
    cube = rng.uniform(-1, 1, (N, 3))
    unit = cube / np.linalg.norm(cube, axis=1, keepdims=True)
    pvalues = [stats.kstest(unit[:, axis], stats.uniform(loc=-1, scale=2).cdf).pvalue for axis in range(3)]
    assert min(pvalues) < 1e-4


def test_attitudes_unit_quaternions_and_uniform(cases):
    np.testing.assert_allclose(np.linalg.norm(cases.q0, axis=1), 1.0, atol=1e-14)
    assert np.all(cases.q0[:, 3] >= 0.0)
    # uniform on SO(3): the rotation angle theta = 2 acos(q4) has density (1 - cos theta)/pi on [0, pi]
    theta = 2.0 * np.arccos(np.clip(cases.q0[:, 3], -1, 1))
    cdf = lambda x: (x - np.sin(x)) / np.pi  # noqa: E731
    assert stats.kstest(theta, cdf).pvalue > 1e-4


def test_beta_m_and_phase_ranges(cases):
    assert np.all((cases.beta_m >= -np.pi) & (cases.beta_m <= np.pi))
    assert stats.kstest(cases.beta_m, stats.uniform(loc=-np.pi, scale=2 * np.pi).cdf).pvalue > 1e-4
    period = paper_cases.PERIOD
    assert np.all(np.abs(cases.t0) <= period / 2)
    np.testing.assert_allclose(cases.arg_lat0, 2 * np.pi * cases.t0 / period, rtol=1e-15)
    shifted = np.angle(np.exp(1j * (cases.beta_m + geomag.PAPER_DIPOLE.earth_rate * cases.t0)))
    np.testing.assert_allclose(np.exp(1j * cases.beta_m_start), np.exp(1j * shifted), atol=1e-12)
    assert np.all(np.abs(cases.beta_m_start) <= np.pi)


def test_deterministic_with_seed_and_named_streams():
    a, b, c = mc.sample_cases(50, 3), mc.sample_cases(50, 3), mc.sample_cases(50, 4)
    for name in ('omega0', 'q0', 'beta_m', 't0'):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        assert not np.allclose(getattr(a, name), getattr(c, name))
    # named streams: more cases extend each quantity's sequence without changing its first draws
    longer = mc.sample_cases(80, 3)
    for name in ('omega0', 'q0', 'beta_m', 't0'):
        np.testing.assert_array_equal(getattr(longer, name)[:50], getattr(a, name))
    # and the streams are distinct from each other
    assert not np.allclose(mc.stream(3, 'beta_m').random(5), mc.stream(3, 'orbit_phase').random(5))


def test_config_rejects_bad_values():
    for bad in (dict(n_cases=1), dict(gain_scales=()), dict(gain_scales=(1.0, -1.0)), dict(inclination_deg=200.0),
                dict(angular_momentum=0.0), dict(moments=(0.3, 0.3)), dict(duration_orbits=float('nan'))):
        with pytest.raises(ValueError):
            mc.MonteCarloConfig(**bad)


@pytest.fixture(scope='module')
def small_study():
    """20 cases x 3 gains, 2.2 orbits at most, coarse steps (0.7 rad, 30 s): a smoke run of the
    pipeline, not an accuracy test (the default 0.1 rad step is the validated one)."""
    config = mc.MonteCarloConfig(n_cases=20, gain_scales=(0.5, 1.0, 2.0), seed=11, duration_orbits=2.2,
                                 step_angle=0.7, max_step=30.0)
    calls = []
    result = mc.run(config, progress=lambda fraction, info: calls.append((fraction, info)))
    return config, result, calls


def test_small_study_runs(small_study):
    config, result, calls = small_study
    fractions = [f for f, _ in calls]
    assert fractions[-1] == 1.0 and all(0.0 <= f <= 1.0 for f in fractions)
    assert all(b >= a - 1e-12 for a, b in zip(fractions, fractions[1:]))
    rows = result.table()
    assert [r['gain_scale'] for r in rows] == [0.5, 1.0, 2.0]
    for r, g in zip(rows, result.gains):
        assert set(mc.TABLE_COLUMNS) <= set(r)
        assert r['n_cases'] == 20 and r['n_t95'] == 20
        # every case saturates all coils at the start: peak sum |m_i| near 6 A m^2 (4.3 to 6 in the errata)
        assert 4.0 <= r['peak_min_Am2'] <= r['peak_max_Am2'] <= 6.0 + 1e-12
        assert 0.3 < r['t95_mean_orbits'] < 2.0
        finite = g.tF_orbits[np.isfinite(g.tF_orbits)]
        assert np.all(finite > g.t95_orbits[np.isfinite(g.tF_orbits)])
        np.testing.assert_allclose(r['t95_mean_orbits'], np.nanmean(g.t95_orbits))
        np.testing.assert_allclose(r['E_mean_Am2orbit'], r['E_mean_Am2s'] / config.period)
    # the gain is (30) per case with xi_m at the start, scaled
    np.testing.assert_allclose(result.gains[2].gain_Nms, 4.0 * result.gains[0].gain_Nms)
    xi0 = geomag.magnetic_geometry(0.0, np.radians(65.0), result.cases.beta_m_start, 0.0, geomag.PAPER_DIPOLE)[0]
    expected = 2 * (2 * np.pi / config.period) * (1 + np.sin(xi0)) * 0.33
    np.testing.assert_allclose(result.gains[1].gain_Nms, expected, rtol=1e-12)


def test_small_study_outputs(small_study, tmp_path):
    config, result, _ = small_study
    paths = mc.write_outputs(result, tmp_path)
    with open(paths['table.csv']) as handle:
        table = list(csv.DictReader(handle))
    assert tuple(table[0].keys()) == mc.TABLE_COLUMNS and len(table) == 3
    markdown = paths['table.md'].read_text()
    assert markdown.count('\n') == 2 + 3 and 't95' in markdown and 'tF' in markdown and 'E [' in markdown
    parameters = json.loads(paths['parameters.json'].read_text())
    assert parameters['config']['n_cases'] == 20 and parameters['config']['inclination_deg'] == 65.0
    assert parameters['sampling']['streams'] == list(mc.STREAMS)
    assert paths['montecarlo.png'].read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    with open(paths['cases.csv']) as handle:
        assert len(list(csv.DictReader(handle))) == 3 * 20


def test_study_is_reproducible():
    """The same seed gives the same numbers, bit for bit (a short run, twice)."""
    config = mc.MonteCarloConfig(n_cases=5, gain_scales=(1.0,), seed=5, duration_orbits=0.15, step_angle=0.5)
    first, second = mc.run(config), mc.run(config)
    for name in ('final_rate_radps', 'peak_dipole_sum_Am2', 'gain_Nms'):
        np.testing.assert_array_equal(getattr(first.gains[0], name), getattr(second.gains[0], name))
    assert np.all(first.gains[0].final_rate_radps < np.linalg.norm(first.cases.omega0, axis=1))


def test_command_line_rejects_bad_gain(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / 'tools' / 'detumble_montecarlo.py'), '--gains', '1,-2',
                           '--out', str(tmp_path / 'mc')], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and 'gain_scales' in proc.stderr


@pytest.mark.parametrize('name', ['detumble-a', 'detumble-a-star', 'detumble-b', 'detumble-c',
                                  'detumble-b-sensors', 'detumble-b-duty'])
def test_scenario_files_validate(name):
    proc = subprocess.run([sys.executable, '-m', 'gnc_sim.orchestrator', 'check', name], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert 'is valid' in proc.stdout


def test_case_c_scenario_puts_field_along_spin_axis():
    """detumble-c's beta_m and start phase are the solved geometry (b_B(0) along e1)."""
    import yaml
    document = yaml.safe_load((ROOT / 'scenarios' / 'detumble-c.yaml').read_text())
    shared = document['/**']['ros__parameters']
    beta, u0 = paper_cases.case_c_geometry()
    assert math.isclose(shared['beta_m_deg'] - shared['raan_deg'], math.degrees(beta), abs_tol=1e-9)
    assert math.isclose(shared['arg_lat0_deg'], math.degrees(u0), abs_tol=1e-9)
    from gnc_core.attitude import quaternion as quat
    b_orbit = geomag.field_orbit_frame(0.0, shared['orbit_radius_m'], 2 * np.pi / shared['orbit_period_s'],
                                       np.radians(shared['inclination_deg']), np.radians(shared['beta_m_deg']),
                                       np.radians(shared['raan_deg']), np.radians(shared['arg_lat0_deg']),
                                       geomag.PAPER_DIPOLE)
    b_body = quat.rotate(quat.normalize(document['attitude_plant']['ros__parameters']['initial_quaternion']), b_orbit)
    assert np.linalg.norm(b_body[1:]) / np.linalg.norm(b_body) < 1e-9
    a_star = yaml.safe_load((ROOT / 'scenarios' / 'detumble-a-star.yaml').read_text())
    assert a_star['/**']['ros__parameters']['neglect_field_rotation'] is True


def test_figures_write_components_plot(tmp_path):
    """detumble_ctrl.figures also writes omega_components.png (Figs. 3/4/5-like) and keeps its keys."""
    import yaml
    from detumble_ctrl import figures
    document = yaml.safe_load((ROOT / 'scenarios' / 'detumble-c.yaml').read_text())
    nodes = document['scenario']['nodes']
    (tmp_path / 'scenario.yaml').write_text(yaml.safe_dump({'scenario': {'nodes': nodes}}))
    (tmp_path / 'params').mkdir()
    for name in ('attitude_plant', 'detumble_ctrl'):
        params = dict(document['/**']['ros__parameters'], **document[name]['ros__parameters'])
        (tmp_path / 'params' / f'{name}.yaml').write_text(yaml.safe_dump({name: {'ros__parameters': params}}))
    states, commands = [], []
    for k in range(400):
        sec, nsec = divmod(k * 500_000_000, 1_000_000_000)
        head = {'header.stamp.sec': str(sec), 'header.stamp.nanosec': str(nsec)}
        w = math.exp(-k / 40.0)
        states.append(dict(head, **{'angular_velocity_body_radps.x': repr(w), 'angular_velocity_body_radps.y': '0.0',
                                    'angular_velocity_body_radps.z': repr(0.1 * w), 'magnetic_field_body_t.x': '0.0',
                                    'magnetic_field_body_t.y': '2e-05', 'magnetic_field_body_t.z': '0.0'}))
        commands.append(dict(head, **{'dipole_body_am2.x': '2.0', 'dipole_body_am2.y': '-2.0',
                                      'dipole_body_am2.z': '0.5'}))
    out = figures.compute(tmp_path, {figures.STATE_TOPIC: states, figures.COMMAND_TOPIC: commands})
    for key in ('t95_orbits', 'tF_orbits', 'final_rate_radps', 'energy_Am2s', 'peak_dipole_sum_Am2', 'parameters'):
        assert key in out
    assert out['peak_dipole_sum_Am2'] == 4.5
    for name in ('detumbling.png', 'omega_components.png'):
        assert (tmp_path / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def _coarse(**changes):
    """A short, coarse study (a smoke of the pipeline, not an accuracy test)."""
    values = dict(n_cases=20, gain_scales=(0.5, 1.0), seed=3, duration_orbits=0.1, step_angle=0.7, max_step=30.0)
    return mc.MonteCarloConfig(**{**values, **changes})


def _assert_same_study(a, b):
    np.testing.assert_array_equal(a.cases.omega0, b.cases.omega0)
    for ga, gb in zip(a.gains, b.gains, strict=True):
        for name in ('gain_Nms', 't95_orbits', 'tF_orbits', 'energy_Am2s', 'peak_dipole_sum_Am2', 'final_rate_radps'):
            np.testing.assert_array_equal(getattr(ga, name), getattr(gb, name), err_msg=name)
        assert ga.n_steps == gb.n_steps
    strip = lambda rows: [{k: v for k, v in r.items() if k != 'wall_s'} for r in rows]  # noqa: E731
    assert json.dumps(strip(a.table())) == json.dumps(strip(b.table()))


def test_one_chunk_is_the_single_batch():
    """chunk_cases >= n_cases: exactly the one batch of every case (the numbers from before chunks)."""
    config = _coarse(chunk_cases=1000)
    result = mc.run(config)
    for scale, gain in zip(config.gain_scales, result.gains):
        whole = mc.run_gain(config, mc.sample(config), scale)
        np.testing.assert_array_equal(gain.tF_orbits, whole.tF_orbits)
        np.testing.assert_array_equal(gain.final_rate_radps, whole.final_rate_radps)


def test_chunks_on_dask_workers_give_the_single_process_numbers():
    """20 cases in uneven chunks of 7 (3 chunks) x 2 gains on a real LocalCluster of 2 worker
    processes: merged, the same numbers bit for bit as mc.run in this process."""
    from gnc_sim.campaign import detumble
    config = _coarse(chunk_cases=7)
    assert mc.chunks(config) == [(0, 7), (7, 14), (14, 20)]
    single = mc.run(config)
    on_dask = detumble.run(config, workers=2, stream=None)
    _assert_same_study(single, on_dask)
    # the comparison is of real outcomes: every case was slowed down
    assert np.all(single.gains[1].final_rate_radps < np.linalg.norm(single.cases.omega0, axis=1))
    # and chunking is part of the numerics (the step follows a chunk's fastest rate): one batch differs
    whole = mc.run(_coarse(chunk_cases=20, gain_scales=(1.0,)))
    assert not np.array_equal(whole.gains[0].final_rate_radps, single.gains[1].final_rate_radps)


def test_command_line_on_workers_writes_the_same_table(tmp_path):
    """tools/detumble_montecarlo.py --workers 2 and without: the same table.csv, byte for byte."""
    common = ['--cases', '12', '--gains', '1', '--orbits', '0.01', '--chunk-cases', '5', '--no-progress', '--seed', '4']
    tables = []
    for extra, name in (([], 'one'), (['--workers', '2'], 'dask')):
        proc = subprocess.run([sys.executable, str(ROOT / 'tools' / 'detumble_montecarlo.py'), *common, *extra,
                               '--out', str(tmp_path / name)], capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
        tables.append((tmp_path / name / 'cases.csv').read_text())
    assert tables[0] == tables[1]
