"""Helpers of the attitude node tests: node processes and an in-test lockstep participant.

The nodes under test run as real processes (the executables colcon installed), beside a real sim
clock; this test process joins the graph with a *tester* node that is itself a lockstep
participant and plays the other side (a scripted controller for the plant, a scripted plant for
the controller).
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import yaml

from _processes import NodeProcesses, executable
from _test_node import TestProcessNode

NS = 1_000_000_000
REPO = Path(__file__).resolve().parent.parent


def clock_params(end_s: float, participants: list[str], step_s: float = 0.2) -> dict:
    return {'mode': 'lockstep', 'step_s': step_s, 'start_s': 0.0, 'end_s': end_s,
            'ack_timeout_s': 8.0, 'startup_timeout_s': 30.0, 'participants': participants}


class Processes(NodeProcesses):
    """Node processes of one test, each with a params file and a log in ``directory``."""

    def __init__(self, directory: Path, env: dict[str, str]) -> None:
        super().__init__(directory, env)
        self.directory.mkdir(parents=True, exist_ok=True)

    def start(self, name: str, package: str, exe: str | None, parameters: dict,
              remaps: tuple[str, ...] = ()):
        params = dict(parameters, use_sim_time=True)
        path = self.directory / f'{name}.yaml'
        path.write_text(yaml.safe_dump({name: {'ros__parameters': params}}))
        args = [executable(package, exe), '--ros-args', '-r', f'__node:={name}',
                '--params-file', str(path)]
        for remap in remaps:
            args += ['-r', remap]
        return self.spawn(name, args)


def assert_bad_parameters_exit_2(procs: Processes, package: str, cases, batch: int = 4,
                                 timeout_s: float = 120.0) -> None:
    """Each ``(parameter, params, text)`` case: the node exits 2 with a line naming the parameter
    and containing ``text``. The processes start ``batch`` at a time: all ~20 at once on a loaded
    2-core machine took longer than the former fixed 30 s wait (a flaky failure of the suite);
    ``timeout_s`` now only bounds a hang."""
    for first in range(0, len(cases), batch):
        started = [(i, name, text, procs.start(f'{package}_{i}', package, None, params))
                   for i, (name, params, text) in enumerate(cases) if first <= i < first + batch]
        for i, name, text, proc in started:
            assert proc.wait(timeout=timeout_s) == 2, procs.log(f'{package}_{i}')
            log = procs.log(f'{package}_{i}')
            assert f"parameter '{name}'" in log and text in log, log


class GraphTester(TestProcessNode):
    """This process's node: a lockstep participant named ``tester`` with the given callbacks.

    ``on_tick(t_ns) -> bool`` as for ``LockstepParticipant``; subscriptions are added by the
    test through ``node``.
    """

    def __init__(self, domain_id: int, on_tick: Callable[[int], bool]) -> None:
        from gnc_sim import lockstep
        super().__init__(domain_id, 'tester')
        self.participant = lockstep.LockstepParticipant(self.node, on_tick)

    def wait_for_participants(self, procs: 'Processes', timeout_s: float = 120.0) -> None:
        """Spin until every node process started so far is up as a lockstep participant (its
        ``/clock/ack`` publisher is in the graph), so that the clock, started next, does not
        count their start-up (an IGRF table, imports) against its tick-0 timeout: under load
        that start-up took longer than the timeout. ``timeout_s`` only bounds a hang."""
        from gnc_sim import lockstep
        expected = 1 + len(procs.procs)      # this tester and each process
        self.spin_until(lambda: self.node.count_publishers(lockstep.ACK_TOPIC) >= expected,
                        timeout_s, f'{expected - 1} node processes to be up')


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * NS + msg.header.stamp.nanosec


def vec(v) -> list[float]:
    return [v.x, v.y, v.z]


def run_detumble_b(tmp_path: Path, env: dict[str, str], end_s: float, *, shared: dict | None = None,
                   plant: dict | None = None, controller: dict | None = None,
                   record: tuple[str, ...] = (), timeout_s: float = 280.0) -> Path:
    """Run scenarios/detumble-b.yaml through the orchestrator (real processes) for ``end_s`` of sim
    time with the given parameter changes (shared ``/**``, ``attitude_plant``, ``detumble_ctrl``)
    and extra recorded topics; return the run folder (asserts the run succeeded). ``timeout_s``
    only bounds a hang (just under pytest's 300 s per test, so the run's stderr is reported):
    the former 150 s were exceeded by a healthy run on the loaded 2-core machine."""
    import subprocess
    import sys
    document = yaml.safe_load((REPO / 'scenarios' / 'detumble-b.yaml').read_text())
    document['sim_clock']['ros__parameters']['end_s'] = end_s
    document['/**']['ros__parameters'].update(shared or {})
    document['attitude_plant']['ros__parameters'].update(plant or {})
    document['detumble_ctrl']['ros__parameters'].update(controller or {})
    document['scenario']['record'] = list(document['scenario']['record']) + list(record)
    path = tmp_path / 'detumble-b-short.yaml'
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    out = tmp_path / 'run'
    proc = subprocess.run([sys.executable, '-m', 'gnc_sim.orchestrator', 'run', str(path),
                           '--out', str(out), '--no-progress'], env=env, capture_output=True,
                          text=True, timeout=timeout_s)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


def recorded(out: Path, topic: str) -> tuple[list[float], list[dict]]:
    """(stamps [s], rows) of a recorded topic of a run folder."""
    from gnc_sim.orchestrator.recorder import read_csv
    from gnc_sim.orchestrator.scenario import csv_name
    rows = read_csv(out / csv_name(topic))
    return [int(r['header.stamp.sec']) + int(r['header.stamp.nanosec']) / NS for r in rows], rows


def columns(rows: list[dict], prefix: str):
    """(K, 3) array of the x, y, z columns ``prefix.x`` ... of recorded rows."""
    import numpy as np
    return np.array([[float(r[f'{prefix}.{a}']) for a in 'xyz'] for r in rows])
