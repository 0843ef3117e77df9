"""The ROS 2 standard simulation_interfaces services of the sim clock, with real processes.

A client in this test process calls /step_simulation, /get_simulation_state and
/set_simulation_state (the standard's types, built in ros2_ws/src/simulation_interfaces) on a
running clock of the demo graph, and on a whole ``run --paused`` of the demo scenario.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from _test_node import TestProcessNode
from test_lockstep import Processes, clock_args

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parent.parent
NS = 1_000_000_000
STEP_NS = 100_000_000


class Client(TestProcessNode):
    """This process's node: /clock and /clock/status in, the standard services out."""

    def __init__(self, domain_id: int) -> None:
        from gnc_msgs.msg import ClockStatus
        from rosgraph_msgs.msg import Clock
        from simulation_interfaces.srv import (GetSimulationState, SetSimulationState,
                                               StepSimulation)
        from gnc_sim import lockstep
        super().__init__(domain_id, 'standard_client')
        self.ticks: list[int] = []
        self.status = None
        self.node.create_subscription(Clock, '/clock', self._on_clock, lockstep.CLOCK_QOS)
        self.node.create_subscription(ClockStatus, '/clock/status', self._on_status,
                                      lockstep.STATUS_QOS)
        self.clients = {name: self.node.create_client(kind, f'/{name}') for name, kind in
                        (('step_simulation', StepSimulation),
                         ('get_simulation_state', GetSimulationState),
                         ('set_simulation_state', SetSimulationState))}

    def _on_clock(self, msg) -> None:
        self.ticks.append(msg.clock.sec * NS + msg.clock.nanosec)

    def _on_status(self, msg) -> None:
        self.status = msg

    def distinct_ticks(self) -> list[int]:
        return sorted(set(self.ticks))    # (a lockstep tick may be resent: same tick again)

    def call(self, service: str, timeout_s: float = 20.0, **fields):
        client = self.clients[service]
        self.spin_until(client.service_is_ready, timeout_s, f'/{service}')
        request = client.srv_type.Request()
        for name, value in fields.items():
            setattr(request, name, value)
        future = client.call_async(request)
        self.spin_until(future.done, timeout_s, f'the answer of /{service}')
        return future.result()

    def state(self) -> int:
        answer = self.call('get_simulation_state')
        assert answer.result.result == answer.result.OK, answer
        return answer.state.state

    def set_state(self, state: int):
        from simulation_interfaces.msg import SimulationState
        return self.call('set_simulation_state', state=SimulationState(state=state))


@pytest.fixture
def client(ros_domain):
    made = Client(ros_domain.domain_id)
    yield made
    made.close()


def test_the_mapping_uses_the_standard_constants():
    # gnc_sim.clock.standard holds the numbers so that its mapping is testable without ROS:
    # they must be the generated messages' own.
    from simulation_interfaces.msg import Result, SimulationState
    from simulation_interfaces.srv import SetSimulationState, StepSimulation

    from gnc_sim.clock import standard
    for name in standard.STATE_NAMES:
        assert getattr(SimulationState, name) == getattr(standard, name)
    for name in ('FEATURE_UNSUPPORTED', 'OK', 'NOT_FOUND', 'INCORRECT_STATE', 'OPERATION_FAILED'):
        assert getattr(Result, name) == getattr(standard, name)
    for name in ('ALREADY_IN_TARGET_STATE', 'STATE_TRANSITION_ERROR', 'INCORRECT_TRANSITION'):
        assert getattr(SetSimulationState.Response, name) == getattr(standard, name)
    assert StepSimulation.Request().steps == 1                  # the standard's default


def test_standard_services_step_get_and_set_a_running_clock(tmp_path, ros_env, client):
    from simulation_interfaces.msg import Result, SimulationState as S
    from gnc_msgs.srv import StepClock  # noqa: F401 - the old services stay (checked below)
    with Processes(tmp_path, ros_env) as procs:
        procs.start('plant', 'demo_plant')
        # A slow controller: three steps take >= 0.6 s, so an answer given before the steps are
        # done (as /clock/step answers) is caught.
        procs.start('controller', 'demo_controller', 'fault_slowdown_s:=0.2')
        clock = procs.start('sim_clock', 'sim_clock',
                            *clock_args(2.0, 'plant,controller', 'start_paused:=true'))
        assert client.state() == S.STATE_PAUSED
        client.spin_for(0.3)
        assert client.ticks == []                                   # paused: no tick 0 yet

        started = time.monotonic()
        answer = client.call('step_simulation', steps=3)
        took = time.monotonic() - started
        assert answer.result.result == Result.OK, answer
        assert took >= 0.5, f'answered after {took:.2f} s, before the steps were done'
        client.spin_until(lambda: client.status.ticks == 3 and not client.status.waiting_for,
                          10.0, 'the status after three steps')
        client.spin_for(0.5)
        assert client.distinct_ticks() == [0, STEP_NS, 2 * STEP_NS]   # exactly three, then held
        assert client.state() == S.STATE_PAUSED

        assert client.set_state(S.STATE_PLAYING).result.result == Result.OK
        assert client.state() == S.STATE_PLAYING
        refused = client.call('step_simulation', steps=1)
        assert refused.result.result == Result.OPERATION_FAILED
        assert 'playing: pause it first' in refused.result.error_message
        assert client.set_state(S.STATE_PLAYING).result.result == \
            client.clients['set_simulation_state'].srv_type.Response.ALREADY_IN_TARGET_STATE

        assert client.set_state(S.STATE_PAUSED).result.result == Result.OK
        assert client.state() == S.STATE_PAUSED
        client.spin_for(0.5)                       # (the tick in flight is still finished)
        held = client.distinct_ticks()
        client.spin_for(0.6)
        assert client.distinct_ticks() == held and clock.poll() is None

        stop = client.set_state(S.STATE_STOPPED).result
        assert stop.result == Result.FEATURE_UNSUPPORTED and 'cannot reset' in stop.error_message
        assert client.state() == S.STATE_PAUSED and clock.poll() is None

        assert client.set_state(S.STATE_PLAYING).result.result == Result.OK
        client.spin_until(lambda: clock.poll() is not None, 30.0, 'the end of the run')
        assert clock.returncode == 0, procs.log('sim_clock')
        assert client.distinct_ticks() == [k * STEP_NS for k in range(21)]


class _Lines:
    """The lines a process writes to a pipe, read in a thread (so the test never blocks)."""

    def __init__(self, pipe) -> None:
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(pipe,), daemon=True)
        self._thread.start()

    def _read(self, pipe) -> None:
        for line in pipe:
            self.lines.append(line.rstrip('\n'))

    def wait_for(self, text: str, timeout_s: float) -> str:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            found = [line for line in self.lines if text in line]
            if found:
                return found[0]
            time.sleep(0.05)
        raise AssertionError(f'no line with {text!r} within {timeout_s} s: {self.lines[-20:]}')


def _short_stall_demo(tmp_path: Path) -> Path:
    """The demo scenario with a 2 s stall timeout: a pause longer than that must not count."""
    path = tmp_path / 'demo-paused.yaml'
    path.write_text(yaml.safe_dump({'scenario': {'extends': 'demo', 'stall_timeout_s': 2.0},
                                    'sim_clock': {'ros__parameters': {'end_s': 20.0}}}))
    return path


def test_run_paused_waits_for_a_client_and_then_finishes_ok(tmp_path, ros_env):
    from simulation_interfaces.msg import Result, SimulationState as S
    out = tmp_path / 'run'
    proc = subprocess.Popen([sys.executable, '-m', 'gnc_sim.orchestrator', 'run',
                             str(_short_stall_demo(tmp_path)), '--paused', '--out', str(out),
                             '--no-progress'], env=ros_env, cwd=REPO, stderr=subprocess.PIPE,
                            stdout=subprocess.DEVNULL, text=True)
    lines = _Lines(proc.stderr)
    client = None
    try:
        domain = int(lines.wait_for('ROS domain ', 60.0).split('ROS domain ')[1].split(' ')[0])
        hint = lines.wait_for('clock paused at t=0.000 s', 60.0)
        assert '/set_simulation_state' in hint and '/step_simulation' in hint, hint
        client = Client(domain)
        assert client.state() == S.STATE_PAUSED
        client.spin_for(1.0)
        assert client.ticks == [] and proc.poll() is None          # no tick until asked
        # Two steps (so the stall timeout is the scenario's 2 s, not the start-up one), then
        # paused for twice that: no stall may be declared.
        assert client.call('step_simulation', steps=2).result.result == Result.OK
        client.spin_for(4.0)
        assert client.distinct_ticks() == [0, STEP_NS] and proc.poll() is None, lines.lines[-5:]
        assert client.set_state(S.STATE_PLAYING).result.result == Result.OK
        assert proc.wait(timeout=120) == 0, lines.lines[-20:]
    finally:
        if client is not None:
            client.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    results = json.loads((out / 'results.json').read_text())
    assert results['status'] == 'ok' and results['ticks'] == 201, results.get('failure')
