"""The orbit plant node refuses bad parameters at start-up, naming the parameter: every case built in
this process (ParameterError), and a few as the real executable (exit code 2)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_prefix

pytestmark = pytest.mark.ros


def executable(package: str, name: str) -> str:
    return str(Path(get_package_prefix(package)) / 'lib' / package / name)


BAD_PARAMETERS = [   # (-p arguments, the parameter the error must name)
    (['truth_model:=kepler'], 'truth_model'),
    (['integration_step_s:=0.0'], 'integration_step_s'),
    (['thrust_limit:=lots'], 'thrust_limit'),
    (['servicer.thrust_n:=-5.0'], 'servicer.thrust_n'),
    (['target.propellant_kg:=-1.0'], 'target.propellant_kg'),
    (['servicer.propellant_kg:=354.0'], 'servicer.propellant_kg'),          # no dry mass left
    (['delta_v_limit:=lots'], 'delta_v_limit'),
    (['impact_altitude_m:=-1.0'], 'impact_altitude_m'),
    (['servicer.mass_kg:=0.0'], 'servicer.mass_kg'),
    (['servicer.isp_s:=-300.0'], 'servicer.isp_s'),
    (['spacecraft:=[servicer,servicer]'], 'spacecraft'),
    (['servicer.initial_state:=elements', 'servicer.a_m:=7.0e6', 'servicer.e:=1.2', 'servicer.i_deg:=5.0',
      'servicer.raan_deg:=10.0', 'servicer.argp_deg:=0.0', 'servicer.true_anomaly_deg:=0.0'], 'servicer.e'),
    (['servicer.initial_state:=elements', 'servicer.a_m:=7.0e6', 'servicer.e:=-0.1'], 'servicer.e'),
    (['servicer.initial_state:=elements', 'servicer.a_m:=-7.0e6'], 'servicer.a_m'),
    (['servicer.initial_state:=elements', 'servicer.a_m:=6.6e6', 'servicer.e:=0.05', 'servicer.i_deg:=5.0',
      'servicer.raan_deg:=10.0', 'servicer.argp_deg:=0.0', 'servicer.true_anomaly_deg:=0.0'], 'servicer.a_m'),
    (['servicer.initial_state:=cartesian', 'servicer.position_eci_m:=[7.0e6,0.0,0.0]',
      'servicer.velocity_eci_mps:=[0.0,12000.0,0.0]'], 'servicer.position_eci_m'),
    (['target.initial_state:=cartesian', 'target.position_eci_m:=[6.0e6,0.0,0.0]',
      'target.velocity_eci_mps:=[0.0,7000.0,0.0]'], 'target.position_eci_m'),
    (['seed:=1.5'], 'seed'),
    (['constants:=wgs72'], 'constants'),
    (['max_acceleration_mps2:=0.0'], 'max_acceleration_mps2'),
    (['target.disturbance_fraction_of_j2:=-0.1'], 'target.disturbance_fraction_of_j2'),
    (['spacecraft:=[chaser]'], 'chaser.initial_state'),
    (['servicer.initial_state:=elements', 'servicer.a_m:=7.0e6', 'servicer.e:=0.0'], 'servicer.i_deg'),
    (['truth_model:=paper', 'servicer.initial_state:=elements', 'servicer.a_m:=7.0e6', 'servicer.e:=0.01',
      'servicer.i_deg:=63.43494882', 'servicer.raan_deg:=0.0', 'servicer.argp_deg:=0.0',
      'servicer.true_anomaly_deg:=0.0'], 'truth_model'),
]


@pytest.fixture
def context(ros_domain):
    import rclpy
    from rclpy.context import Context
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain.domain_id)
    yield ctx
    ctx.try_shutdown()


@pytest.mark.parametrize('params, parameter', BAD_PARAMETERS, ids=[p for _, p in BAD_PARAMETERS])
def test_bad_parameters_are_refused_naming_the_parameter(context, params, parameter):
    """Built in this process (fast): construction raises ParameterError naming the parameter."""
    from gnc_sim.lockstep import ParameterError
    from orbit_plant.node import OrbitPlantNode
    cli = ['--ros-args'] + [a for p in params for a in ('-p', p)]
    with pytest.raises(ParameterError) as error:
        OrbitPlantNode(context=context, cli_args=cli, start_parameter_services=False)
    assert error.value.parameter == parameter and f"parameter '{parameter}'" in str(error.value)


@pytest.mark.parametrize('params, parameter', [BAD_PARAMETERS[i] for i in (0, 11, 16)],
                         ids=[BAD_PARAMETERS[i][1] for i in (0, 11, 16)])
def test_the_executable_exits_2_naming_the_parameter(ros_env, params, parameter):
    args = [executable('orbit_plant', 'orbit_plant'), '--ros-args'] + [a for p in params for a in ('-p', p)]
    result = subprocess.run(args, env=ros_env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stdout + result.stderr
    assert f"orbit_plant: error: parameter '{parameter}'" in result.stderr, result.stderr
