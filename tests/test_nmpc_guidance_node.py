"""The NMPC guidance node through real ROS (sim clock and guidance as processes, this process as a
fake plant that publishes the reference's own states): lockstep parking (the command is published,
stamped with the state it answers, before the clock moves past its burn start), the status, bad
states rejected with the node running on, the state timeout falling back to the reference command,
and bad parameters refused at start-up naming them (exit 2)."""

from __future__ import annotations

import json
import math
import subprocess

import numpy as np
import pytest

from _processes import NodeProcesses, executable
from _test_node import TestProcessNode
from gnc_core.guidance.reference import design_reference
from gnc_core.guidance.table1 import example_states

pytestmark = pytest.mark.ros

NS = 1_000_000_000
STEP_S = 5.0
END_S = 1700.0              # decisions at 45 s (impulse 1) and 1585 s (impulse 2, planned 1581.8 s)
WITHHELD_TARGET_AT = 1585 * NS



@pytest.fixture(scope='module')
def reference_file(tmp_path_factory):
    servicer, target = example_states()
    reference = design_reference(servicer, target)
    path = tmp_path_factory.mktemp('reference') / 'reference.json'
    path.write_text(json.dumps(reference.summary()))
    return reference, path


class FakePlant(TestProcessNode):
    """A lockstep participant publishing the reference's states each tick, with injected bad ones."""

    def __init__(self, domain_id, reference):
        super().__init__(domain_id, 'fake_plant')
        from gnc_msgs.msg import GuidanceStatus, ImpulseCommand, OrbitState

        from gnc_sim import lockstep
        self.lockstep, self.reference, self.OrbitState = lockstep, reference, OrbitState
        self.commands, self.statuses = [], []
        self.tick_ns = None
        # Created before the participant's /clock subscription: when a command and the next tick are
        # both waiting, the command is taken first, so "arrived before the tick" is what we observe.
        self.node.create_subscription(ImpulseCommand, '/servicer/impulse_command', self._on_command,
                                      lockstep.DATA_QOS)
        self.node.create_subscription(GuidanceStatus, '/guidance/status', self.statuses.append, lockstep.DATA_QOS)
        self.pubs = {name: self.node.create_publisher(OrbitState, f'/{name}/orbit_state', lockstep.DATA_QOS)
                     for name in ('servicer', 'target')}
        self.participant = lockstep.LockstepParticipant(self.node, self._on_tick)

    def _on_command(self, msg):
        self.commands.append((msg, self.tick_ns))

    def state(self, name, t_ns, rv, spacecraft=None, frame='eci'):
        msg = self.OrbitState(spacecraft=spacecraft or name)
        msg.header.frame_id = frame
        self.lockstep.time_msg(t_ns, msg.header.stamp)
        p, v = msg.position_eci_m, msg.velocity_eci_mps
        p.x, p.y, p.z, v.x, v.y, v.z = (float(c) for c in rv)
        self.pubs[name].publish(msg)

    def _on_tick(self, t_ns):
        self.tick_ns = t_ns
        t = t_ns / NS
        servicer, target = self.reference.state(t), self.reference.target_state(t)
        if t_ns == 10 * NS:
            self.state('servicer', t_ns, np.full(6, math.nan))                 # NaN: rejected
        if t_ns == 25 * NS:
            self.state('servicer', t_ns, servicer, spacecraft='chaser')         # wrong spacecraft
            self.state('target', t_ns, target, frame='lvlh')                    # wrong frame
        self.state('servicer', t_ns, servicer)
        if t_ns != WITHHELD_TARGET_AT:
            self.state('target', t_ns, target)
        if t_ns == 20 * NS:
            self.state('servicer', 15 * NS, self.reference.state(15.0))          # out of order
        return True




def test_decisions_park_the_tick_bad_states_are_rejected_and_a_missing_state_falls_back(
        tmp_path, ros_env, ros_domain, reference_file):
    reference, path = reference_file
    plant = FakePlant(ros_domain.domain_id, reference)
    try:
        commands = {
            'guidance': [executable('nmpc_guidance', 'nmpc_guidance'), '--ros-args', '-p', 'use_sim_time:=true',
                         '-p', 'reference.source:=file', '-p', f'reference.file:={path}',
                         '-p', 'process_model:=first_order', '-p', 'ga.horizon.population:=6',
                         '-p', 'ga.horizon.generations:=3', '-p', 'state_timeout_s:=1.0', '-p', 'seed:=3'],
            'sim_clock': [executable('gnc_sim', 'sim_clock'), '--ros-args', '-p', 'use_sim_time:=true',
                          '-p', 'mode:=lockstep', '-p', f'step_s:={STEP_S}', '-p', f'end_s:={END_S}',
                          '-p', 'ack_timeout_s:=20.0', '-p', 'participants:=[guidance,fake_plant]'],
        }
        with NodeProcesses(tmp_path, ros_env) as procs:
            for name, args in commands.items():
                procs.spawn(name, args)
                if name == 'guidance':     # its subscriptions matched before the clock starts
                    plant.spin_until(lambda: all(p.get_subscription_count() > 0 for p in plant.pubs.values()),
                                     30.0, "guidance's state subscriptions")
            plant.spin_until(lambda: procs.code('sim_clock') is not None, 60.0, 'the clock to finish')
            plant.spin_until(lambda: len(plant.statuses) >= 2, 5.0, 'two statuses')
            assert procs.code('sim_clock') == 0, procs.log('sim_clock')
            assert procs.code('guidance') is None, 'guidance keeps running'
    finally:
        plant.close()
    log = (tmp_path / 'guidance.log').read_text()
    # Impulse 1: solved at the first tick at or after t_1 - 15 s = 45 s; the command answers the
    # state stamped 45 s, its burn starts there, and it arrived before the clock's next tick.
    first, tick_when_received = plant.commands[0]
    assert len(plant.commands) == 2
    assert first.header.stamp.sec == 45 and first.burn_start.sec == 45 and first.burn_start.nanosec == 0
    assert tick_when_received == 45 * NS
    assert first.header.frame_id == 'eci' and first.spacecraft == 'servicer' and first.burn_duration_s == 30.0
    status = plant.statuses[0]
    assert status.horizon == 1 and not status.fallback and status.message == ''
    assert status.process_model == 'first_order' and 1 <= status.generations <= 3
    assert math.isfinite(status.cost) and status.kind == 'tracking' and status.header.frame_id == 'eci'
    # The reference's own states: the correction is small (the reference is a two-body trajectory,
    # the model has J2), well inside the +-100 m/s box.
    dv = np.array([first.delta_v_eci_mps.x, first.delta_v_eci_mps.y, first.delta_v_eci_mps.z])
    assert np.linalg.norm(dv - reference.impulses.delta_v[0]) < 100.0
    # Impulse 2: the target's state never came; after state_timeout_s the reference command.
    second, tick_when_received = plant.commands[1]
    assert second.burn_start.sec == 1585 and tick_when_received == WITHHELD_TARGET_AT
    dv = np.array([second.delta_v_eci_mps.x, second.delta_v_eci_mps.y, second.delta_v_eci_mps.z])
    assert np.allclose(dv, reference.impulses.delta_v[1])
    status = plant.statuses[1]
    assert status.horizon == 2 and status.fallback and 'no state of target' in status.message
    assert math.isnan(status.cost)
    assert 'no state of target stamped t=1585.000000000 s within state_timeout_s = 1 s' in log
    # Bad states: each rejected with a logged error, the node ran on.
    for words in ('stamped t=10.000000000 s rejected: position/velocity contain NaN or Inf',
                  "stamped t=25.000000000 s rejected: spacecraft 'chaser', expected 'servicer'",
                  "stamped t=25.000000000 s rejected: header.frame_id 'lvlh', expected 'eci'",
                  'stamped t=15.000000000 s rejected: out of order (newest received t=20.000000000 s)'):
        assert any('ERROR' in line and words in line for line in log.splitlines()), (words, log)


@pytest.mark.parametrize('parameter, value, words', [
    ('weights.tracking.Q', '[1.0,1.0,1.0,1.0,1.0,0.0]', 'must be positive definite'),
    ('weights.final.H', '[1.0,2.0,3.0]', 'must be a list of 6 numbers'),
    ('weights.final.R', '[1.0,0.5,0.0,0.0,1.0,0.0,0.0,0.0,1.0]', 'must be symmetric'),
    ('ga.final.population', '1', 'must be >= 2'),
    ('ga.mutation_base', '0.7', 'must be <= 0.5'),
    ('ga.crossover_rate', '-0.1', 'must be >= 0.0'),
    ('process_model', 'euler', 'must be one of paper, first_order, cowell'),
    ('u_max_mps2', '0.0', 'must be > 0.0'),
    ('propulsion.thrust_n', '0.0', 'must be > 0.0'),
    ('propulsion.propellant_kg', '354.0', 'must be below propulsion.mass_kg = 354.0 kg'),
    ('reference.transfer_time_s', '3000.0', 'no smooth 5-impulse reference'),
    ('reference.source', 'later', 'must be one of paper_example, file, online'),
    ('reference.max_transfer_time_s', '-1.0', 'must be > 0.0'),
    ('design_delay_s', '0.0', 'must be > 0.0'),
    ('hold.period_s', '-300.0', 'must be >= 0.0'),
    ('hold.period_s', '20.0', 'longer than the burn (30 s)'),
    ('hold.radius_m', 'nan', 'must be a finite number'),
    ('hold.offset_rtn_m', '[0.0,1.0]', 'must be a list of 3 numbers'),
])
def test_bad_parameters_are_refused_at_start_up_naming_them(ros_env, parameter, value, words):
    proc = subprocess.run([executable('nmpc_guidance', 'nmpc_guidance'), '--ros-args', '-p',
                           f'{parameter}:={value}'], env=ros_env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert f"guidance: error: parameter '{parameter}'" in proc.stderr and words in proc.stderr, proc.stderr
