"""One run of a scenario: start the graph, watch it, stop it, write the results (the ROS shell).

Order of a run: validate (before anything exists) -> lease a ROS domain -> create the output
folder -> start the recorder and every node, the clock paused -> wait until every recorded topic
is connected to its publishers and the clock's resume service is there -> resume the clock ->
watch (progress, exits, clock status, stalls) -> drain the recorder -> stop every node ->
figures -> results.json.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as dt
import os
import resource
import signal
import sys
import threading
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, TextIO

from gnc_sim.domain import DomainLease, acquire_domain
from gnc_sim.param_schedule import CHANGES_TOPIC

from . import results as results_mod
from . import rundir, supervise
from .live import DEFAULT_HOST, LiveView
from .progress import Progress
from .recorder import CLOCK_TOPIC, MAIN_BAG, WALL_BAG, WALL_TOPICS, Recorder
from .scenario import (RECORDER_NAME, STALL_MARGIN_S, ClockSpec, Scenario, ScenarioError,
                       figures_function, load_scenario)
from .supervise import Observation, Outcome

# Types of the clock's own topics (known before the clock starts, so they can be recorded).
CLOCK_TOPIC_TYPES = {'/clock': 'rosgraph_msgs/msg/Clock',
                     '/clock/status': 'gnc_msgs/msg/ClockStatus',
                     '/clock/ack': 'gnc_msgs/msg/TickAck',
                     '/clock/parked': 'gnc_msgs/msg/TickParked'}
RESUME_SERVICE = '/clock/resume'
# What a paused start prints: how to go on (docs/clock-protocol.md, "Standard simulation control").
PAUSED_HINT = ('clock paused at t={start} s (everything connected, tick 0 not yet published); '
               'resume: ros2 service call /set_simulation_state '
               "simulation_interfaces/srv/SetSimulationState '{{state: {{state: 1}}}}' "
               '(or /clock/resume std_srvs/srv/Trigger); step N ticks: ros2 service call '
               "/step_simulation simulation_interfaces/srv/StepSimulation '{{steps: N}}' "
               "(or /clock/step gnc_msgs/srv/StepClock '{{ticks: N}}'); state: "
               'ros2 service call /get_simulation_state simulation_interfaces/srv/GetSimulationState')
LOOP_SPIN_S = 0.05           # longest wait of one executor turn [s]
CHECK_INTERVAL_S = 0.1       # how often exits, status and stalls are checked [s]
FLUSH_INTERVAL_S = 0.5       # how often the CSVs are flushed [s]
DRAIN_QUIET_S = 0.3          # after the end, stop once no message came for this long [s]
DRAIN_MAX_S = 5.0            # longest drain, and wait for the clock to exit [s]
HEALTH_WAIT_S = 6.0          # longest wait for every node's final health counts after the drain [s]
HEALTH_QUIET_S = 0.5         # after the nodes exited, spin at most this long for them [s]
STATUS_GRACE_S = 1.0         # after the clock exits, wait this long for its last status [s]
BAG_SETTLE_S = 0.5           # bag: all: start once no new topic appeared for this long [s]
FAILED_DRAIN_MAX_S = 2.0     # a failed run: the longest wait for messages still in flight [s, wall]
EXIT_REASON_LINES = 400      # log lines searched for a node's 'exiting with code N: <why>' line
DISCOVER_INTERVAL_S = 1.0    # bag: all: how often the run looks for topics that appeared [s]


@dataclass
class RunResult:
    """What ``run_scenario`` returns: the folder, results.json's content and the exit code."""

    run_dir: Path
    results: dict[str, Any]
    exit_code: int

    @property
    def status(self) -> str:
        return self.results['status']

    @property
    def ok(self) -> bool:
        """A clean run: finished, and no node counted a warning."""
        return self.status == 'ok'

    @property
    def finished(self) -> bool:
        """Finished: 'ok' or 'ok_with_warnings' (exit code 0 either way)."""
        return self.status in results_mod.FINISHED


def run_scenario(scenario: str | os.PathLike | Scenario = 'demo',
                 out: str | os.PathLike | None = None, seed: int | None = None,
                 in_process: bool = False, progress: bool = True,
                 stream: TextIO | None = None, overrides: list[str] | tuple[str, ...] = (),
                 paused: bool = False, foxglove: int | None = None,
                 foxglove_host: str = DEFAULT_HOST) -> RunResult:
    """Run a scenario (name, path or loaded Scenario); raises ScenarioError before any start.

    :param out: output folder (must not exist or be empty); default runs/<name>-<UTC stamp>.
    :param seed: overrides the scenario's seed for every node.
    :param in_process: all nodes in this process on one executor instead of one process each.
    :param progress: print progress (sim time, ticks/s, ETA) to ``stream`` (default stderr).
    :param overrides: ``NODE.PARAM=VALUE`` parameter overrides (``--set``; scenario.apply_overrides).
    :param paused: leave the clock paused once everything is connected (``--paused``): nothing
        ticks until a client resumes or steps it; no stall is declared meanwhile.
    :param foxglove: serve the run's topics to the Foxglove app on this port (0: any free one)
        while it runs (live.LiveView); LiveViewError, before anything starts, if it cannot.
    :param foxglove_host: the address the live view binds to (loopback unless you choose).
    """
    spec = scenario if isinstance(scenario, Scenario) else load_scenario(
        scenario, seed=seed, in_process=in_process, overrides=overrides)
    if paused:    # the same as the clock's start_paused: true in the scenario
        spec = dataclasses.replace(spec, clock=dataclasses.replace(spec.clock, start_paused=True))
    out_dir = Path(out) if out is not None else rundir.default_run_dir(spec)
    rundir.check_out_dir(out_dir)
    stream = stream or sys.stderr
    with _live_view(foxglove, foxglove_host, stream) as live, acquire_domain() as lease, \
            _run_environment(lease), _signals() as interrupts:
        params = rundir.create(spec, out_dir)
        if (out_dir / 'fastdds.xml').exists():
            os.environ[rundir.PROFILES_ENV] = str(out_dir / 'fastdds.xml')
        rundir.write_run_env(out_dir, lease.domain_id, os.environ.get(rundir.PROFILES_ENV))
        print(f'run folder {out_dir}, ROS domain {lease.domain_id} (a shell on it: source env.sh {out_dir})',
              file=stream, flush=True)
        if in_process:
            return _run_in_process(spec, out_dir, params, lease, interrupts, stream, progress, live)
        from .hosts import ProcessHost
        run = _Run(spec, out_dir, params, lease, ProcessHost, interrupts,
                   Progress(spec.clock.end_s, stream=stream, enabled=progress), stream, live)
        return run.execute()


@contextlib.contextmanager
def _live_view(port: int | None, host: str, stream: TextIO) -> Iterator[LiveView | None]:
    """The Foxglove live view while the run lasts (None without ``foxglove``). Started before the
    run's domain and folder, so that a port in use stops the run before anything exists."""
    if port is None:
        yield None
        return
    live = LiveView(host, port)
    print(live.banner(), file=stream, flush=True)
    try:
        yield live
    finally:
        live.close()


def _run_in_process(spec: Scenario, out_dir: Path, params: dict[str, Path], lease: DomainLease,
                    interrupts: '_Interrupts', stream: TextIO, progress: bool,
                    live: LiveView | None) -> RunResult:
    """All nodes here; fds 1 and 2 go to the combined log, progress to a copy of ``stream``."""
    from .inprocess import COMBINED_LOG, InProcessHost, captured_output, split_log
    with _unredirected(stream) as progress_stream:
        with captured_output(out_dir / 'logs' / COMBINED_LOG):
            run = _Run(spec, out_dir, params, lease, InProcessHost, interrupts,
                       Progress(spec.clock.end_s, stream=progress_stream, enabled=progress),
                       progress_stream, live)
            result = run.execute()
    split_log(out_dir / 'logs' / COMBINED_LOG, out_dir, [n.name for n in spec.nodes])
    return result


@contextlib.contextmanager
def _unredirected(stream: TextIO) -> Iterator[TextIO]:
    """A stream that still reaches the terminal after fds 1 and 2 are redirected."""
    try:
        fd = stream.fileno()
    except (AttributeError, OSError, ValueError):
        yield stream
        return
    if fd not in (1, 2):
        yield stream
        return
    stream.flush()
    copy = os.fdopen(os.dup(fd), 'w', buffering=1)
    try:
        yield copy
    finally:
        copy.close()


@contextlib.contextmanager
def _run_environment(lease: DomainLease) -> Iterator[None]:
    """This process's environment gets the run's domain while the run lasts (for rclpy.init)."""
    saved = dict(os.environ)
    os.environ.clear()
    os.environ.update(lease.env(saved))
    try:
        yield
    finally:
        os.environ.clear()
        os.environ.update(saved)


class _Interrupts:
    """The name of the first SIGINT / SIGTERM received, if any."""

    def __init__(self) -> None:
        self.received: str | None = None

    def handler(self, signum, _frame) -> None:
        self.received = self.received or signal.Signals(signum).name


@contextlib.contextmanager
def _signals() -> Iterator[_Interrupts]:
    """SIGINT and SIGTERM set a flag the loop checks (main thread only; else left alone)."""
    interrupts = _Interrupts()
    if threading.current_thread() is not threading.main_thread():
        yield interrupts
        return
    saved = {s: signal.signal(s, interrupts.handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield interrupts
    finally:
        for signum, previous in saved.items():
            signal.signal(signum, previous)


class _Run:
    """The state of one run between start and results.json."""

    def __init__(self, spec: Scenario, out: Path, params: dict[str, Path], lease: DomainLease,
                 host_type, interrupts: _Interrupts, progress: Progress,
                 stream: TextIO | None = None, live: LiveView | None = None) -> None:
        self.spec = spec
        self.stream = stream or sys.stderr
        self.live = live
        self.out = out
        self.params = params
        self.interrupts = interrupts
        self.progress = progress
        self.started_monotonic = time.monotonic()
        self.facts = results_mod.RunFacts(run_dir=out, domain_id=lease.domain_id,
                                          in_process=host_type.IN_PROCESS,
                                          started_utc=dt.datetime.now(dt.timezone.utc))
        self.host_type = host_type
        self.clock_started: float | None = None
        self.clock_exit_seen: float | None = None
        self.paused_seen: float | None = None   # when the clock last reported itself paused

    # -- the whole run --------------------------------------------------------------------

    def execute(self) -> RunResult:
        import rclpy
        from rclpy.context import Context
        from rclpy.signals import SignalHandlerOptions
        context = Context()
        rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']),
                   signal_handler_options=SignalHandlerOptions.NO)
        from gnc_sim.lockstep import make_executor
        executor = make_executor(context)
        recorder = host = None
        try:
            recorder = self._recorder(context)
            if recorder is None:
                return self._finish(Outcome(False, RECORDER_NAME, self._recorder_error,
                                            supervise.NODE_EXIT), None, None)
            executor.add_node(recorder.node)
            host = self.host_type(self.spec, self.out, self.params, context, executor)
            outcome = self._supervise(recorder, host)
        except Exception as exc:  # noqa: BLE001 - a bug must still stop nodes and leave results
            outcome = Outcome(False, 'orchestrator', f'orchestrator error: {exc!r}',
                              supervise.NODE_ERROR)
            traceback.print_exc()
        finally:
            self._stop(host, recorder)
            executor.shutdown(timeout_sec=1.0)
            context.try_shutdown()
        return self._finish(outcome, recorder, host)

    def _recorder(self, context) -> Recorder | None:
        """The recorder node; None (and ``_recorder_error``) for a bad parameter of it."""
        try:
            return Recorder(context, self.params[RECORDER_NAME], self.out,
                            lockstep=self.spec.clock.mode == 'lockstep', live=self.live)
        except ValueError as exc:
            if not hasattr(exc, 'parameter'):
                raise
            self._recorder_error = f"node '{RECORDER_NAME}' failed at start-up: {exc}"
            return None

    def _supervise(self, recorder: Recorder, host) -> Outcome:
        outcome = self._start_graph(recorder, host)
        if outcome is None:
            outcome = self._watch(recorder, host)
        if outcome.ok:
            self._drain(recorder, host)
        else:      # what was published before the fault is recorded too (a plant's last state)
            self._take_in_flight(recorder, host, time.monotonic() + FAILED_DRAIN_MAX_S)
        return outcome

    # -- start-up ---------------------------------------------------------------------------

    def _start_graph(self, recorder: Recorder, host) -> Outcome | None:
        """Start every node (the clock paused), wait until the recording is ready, resume the
        clock; an Outcome on failure. Starting all at once lets discovery run in parallel."""
        from std_srvs.srv import Trigger
        failed = host.start([n.name for n in self.spec.nodes])
        if failed:
            return failed
        deadline = time.monotonic() + self.spec.startup_timeout_s
        pending = {s.topic: s for s in self.spec.record}
        resume = recorder.node.create_client(Trigger, RESUME_SERVICE)
        last_new = time.monotonic()
        while True:
            taken = len(recorder.routes)
            self._resolve_topics(recorder, pending)
            if self._discover(recorder, pending) or len(recorder.routes) != taken:
                last_new = time.monotonic()
            missing = self._not_ready(recorder, pending)
            if not resume.service_is_ready():
                missing.append((self.spec.clock.node, f"the clock's {RESUME_SERVICE} service "
                                'is not available'))
            if not missing and pending:
                self._resolve_topics(recorder, pending, final=True)
                continue
            if not missing and self._settled(last_new):
                break
            outcome = self._startup_problem(host, missing, deadline)
            if outcome is not None:
                return outcome
            host.spin_once(LOOP_SPIN_S)
        self.clock_started = time.monotonic()
        self._publish_graph(recorder)
        if self.spec.clock.start_paused:  # --paused, or the scenario's: a client resumes it
            print(PAUSED_HINT.format(start=f'{self.spec.clock.start_s:.3f}'), file=self.stream,
                  flush=True)
            return None
        return self._resume(resume, host, deadline)

    def _resume(self, client, host, deadline: float) -> Outcome | None:
        """Call the clock's resume service (from this loop, never inside a callback)."""
        from std_srvs.srv import Trigger
        future = client.call_async(Trigger.Request())
        clock = self.spec.clock.node
        while not future.done():
            outcome = self._startup_problem(host, [(clock, f'{RESUME_SERVICE} did not answer')],
                                            deadline)
            if outcome is not None:
                return outcome
            host.spin_once(LOOP_SPIN_S)
        response = future.result()
        self.clock_started = time.monotonic()
        if not response.success:
            return Outcome(False, clock, f'the clock refused to resume: {response.message}',
                           supervise.STARTUP, clock)
        return None

    def _resolve_topics(self, recorder: Recorder, pending: dict, final: bool = False) -> None:
        """Subscribe the recorder to each pending topic whose publishers are in the graph.

        A topic of unknown type waits for its publishers (its type is theirs). A topic of known
        type (given in scenario.record, or one of the clock's) is subscribed when its publishers
        are seen, or at the latest (``final``) when everything else is ready.
        """
        for topic, spec in list(pending.items()):
            publishers = recorder.publishers(topic)
            type_name = spec.type or CLOCK_TOPIC_TYPES.get(topic)
            if type_name is None:
                types = {t for t, _ in publishers}
                type_name = types.pop() if len(types) == 1 else None
            elif not (publishers or final):
                type_name = None
            if type_name:
                durable = bool(publishers) and all(d for _, d in publishers)
                recorder.subscribe(topic, type_name, durable, record=spec,
                                   bag=self._bag_for(topic, spec.wall))
                del pending[topic]

    def _bag_for(self, topic: str, wall: bool, late: bool = False) -> str | None:
        """The bag a topic goes to: none (``bag: none``), the wall bag (wall-clock quantities,
        topics that depend on wall timing, topics that appeared after the clock started) or the
        reproducible one."""
        if self.spec.bag == 'none':
            return None
        return WALL_BAG if wall or late or topic in WALL_TOPICS else MAIN_BAG

    def _discover(self, recorder: Recorder, pending: dict, late: bool = False) -> bool:
        """``bag: all``: subscribe to every topic of the graph not taken yet; True if any was new.
        (Each is subscribed once its publishers are seen, so the bag has their offered QoS.)
        ``bag: recorded``: the live parameter changes (``/parameter_changes``) only."""
        if self.spec.bag == 'none':
            return False
        new = False
        for topic, type_name in recorder.graph_topics():
            if topic in recorder.routes or topic in pending:
                continue
            if self.spec.bag != 'all' and topic != CHANGES_TOPIC:
                continue
            publishers = recorder.publishers(topic)
            durable = bool(publishers) and all(d for _, d in publishers)
            recorder.subscribe(topic, type_name, durable, bag=self._bag_for(topic, False, late),
                               late=late)
            new = True
        return new

    def _settled(self, last_new: float) -> bool:
        """No new topic for BAG_SETTLE_S (the nodes' topics are all known: with ``bag:
        recorded`` /parameter_changes, which the nodes create with their other topics)."""
        return self.spec.bag == 'none' or time.monotonic() - last_new >= BAG_SETTLE_S

    def _not_ready(self, recorder: Recorder, pending: dict) -> list[tuple[str, str]]:
        """(culprit, what) still missing before the clock may start; empty when ready.

        Node names are not waited for: they reach the graph seconds after the nodes' topics do
        (Fast DDS), and the clock itself waits for its participants' first acknowledgements.
        """
        untyped = [t for t, spec in pending.items()
                   if spec.type is None and t not in CLOCK_TOPIC_TYPES]
        missing = [(t, f"recorded topic '{t}' has no publisher (so its type is unknown; give it "
                    f'in scenario.record as {{topic: {t}, type: pkg/msg/Type}})') for t in untyped]
        if self.spec.bag == 'all' and CLOCK_TOPIC not in recorder.routes:
            missing.append((self.spec.clock.node, f"the clock's {CLOCK_TOPIC} publisher is not "
                            'in the graph yet (the bag would miss tick 0)'))
        for topic, route in recorder.routes.items():
            if route.sink is None and route.bag != MAIN_BAG:
                continue                  # wall bag only: not waited for
            if topic in CLOCK_TOPIC_TYPES and topic != CLOCK_TOPIC:
                continue
            publishers = len(recorder.publishers(topic))
            if publishers and recorder.matched.get(topic, 0) < publishers:
                missing.append((topic, f"recorded topic '{topic}' is not connected to its "
                                'publishers'))
        return missing

    def _startup_problem(self, host, missing: list[tuple[str, str]],
                         deadline: float) -> Outcome | None:
        outcome = self._early_exit(host) or self._interrupted()
        if outcome is None and time.monotonic() > deadline:
            culprit = missing[0][0]
            outcome = Outcome(False, culprit, f'start-up did not complete within '
                              f'{self.spec.startup_timeout_s:.1f} s: '
                              + '; '.join(m for _, m in missing), supervise.STARTUP,
                              culprit if culprit in self.params else None)
        return outcome

    def _early_exit(self, host) -> Outcome | None:
        exits = [(name, how) for name, how, _ in host.exits()]
        if not exits:
            return None
        return supervise.verdict(Observation(now=time.monotonic(), clock=self.spec.clock.node,
                                             sim_time_s=None, exits=exits))

    def _interrupted(self) -> Outcome | None:
        if not self.interrupts.received:
            return None
        return supervise.verdict(Observation(now=time.monotonic(), clock=self.spec.clock.node,
                                             sim_time_s=None,
                                             interrupted=self.interrupts.received))

    # -- the run itself ---------------------------------------------------------------------

    def _watch(self, recorder: Recorder, host) -> Outcome:
        next_check = next_flush = 0.0
        next_discover = time.monotonic() + DISCOVER_INTERVAL_S
        while True:
            host.spin_once(LOOP_SPIN_S)
            now = time.monotonic()
            if now < next_check:
                continue
            next_check = now + CHECK_INTERVAL_S
            self.progress.update(_sim_s(recorder), _ticks(recorder), now)
            if now >= next_flush:
                recorder.flush()
                host.sample_cpu()
                next_flush = now + FLUSH_INTERVAL_S
            if now >= next_discover:
                self._discover(recorder, {}, late=True)
                self._publish_graph(recorder)
                next_discover = now + DISCOVER_INTERVAL_S
            outcome = supervise.verdict(self._observe(recorder, host, now))
            if outcome is not None:
                return outcome

    def _publish_graph(self, recorder: Recorder) -> None:
        """With a live view: the graph as it is now (nodes may come and go during a run)."""
        if self.live is not None:
            self.live.publish_graph(recorder.connection_graph())

    def _observe(self, recorder: Recorder, host, now: float) -> Observation:
        clock = self.spec.clock.node
        clock_code = host.exit_code(clock)
        ended = clock_code == 0 or bool((recorder.status or {}).get('finished'))
        exits = [(name, how) for name, how, code in host.exits()
                 if name != clock and not (ended and code == 0)]
        if clock_code is not None and self.clock_exit_seen is None:
            self.clock_exit_seen = now
        if (recorder.status or {}).get('paused'):
            self.paused_seen = recorder.status_monotonic
        return Observation(
            now=now, clock=clock, sim_time_s=_sim_s(recorder), exits=exits,
            clock_exit=host.describe(clock), clock_exit_code=clock_code,
            status=recorder.status, interrupted=self.interrupts.received,
            last_progress=supervise.last_progress(recorder.last_tick_monotonic,
                                                  self.clock_started, self.paused_seen, now),
            stall_timeout_s=self._stall_timeout(recorder),
            status_grace_over=self.clock_exit_seen is None
            or now - self.clock_exit_seen > STATUS_GRACE_S,
            status_age_s=None if recorder.status_monotonic is None
            else now - recorder.status_monotonic)

    def _stall_timeout(self, recorder: Recorder) -> float:
        """Until tick 1 the clock may wait its own start-up timeout (participants starting)."""
        if recorder.ticks_seen <= 1:
            return max(self.spec.startup_timeout_s, self.spec.stall_timeout_s,
                       self.spec.clock.startup_timeout_s + STALL_MARGIN_S)
        return self.spec.stall_timeout_s

    @staticmethod
    def _take_in_flight(recorder: Recorder, host, end: float) -> None:
        """Spin until the recorder has had no message for DRAIN_QUIET_S (or until ``end``)."""
        quiet_since = time.monotonic()
        while time.monotonic() - quiet_since < DRAIN_QUIET_S and time.monotonic() < end:
            host.spin_once(0.02)
            quiet_since = max(quiet_since, recorder.last_message_monotonic)

    def _drain(self, recorder: Recorder, host) -> None:
        """After the last tick: take in what is still in flight, then end the other nodes while
        the clock exits by itself (it lingers until its last messages are acknowledged)."""
        clock = self.spec.clock.node
        end = time.monotonic() + DRAIN_MAX_S
        self._take_in_flight(recorder, host, end)
        others = [n.name for n in self.spec.nodes if n.name != clock]
        host.interrupt(others)
        while host.exit_code(clock) is None and time.monotonic() < end:
            host.spin_once(0.02)
        # each node publishes its final health counts before it exits (gnc_sim.health): wait
        # for them (or for its exit and a little longer), within HEALTH_WAIT_S
        reporting = [n.name for n in self.spec.nodes if _reports_health(n)]
        deadline = time.monotonic() + HEALTH_WAIT_S
        exited_at = None
        while time.monotonic() < deadline:
            if all(n in recorder.health_final for n in reporting):
                break
            if not host.running(others):
                exited_at = exited_at or time.monotonic()
                if time.monotonic() - exited_at > HEALTH_QUIET_S:
                    break
            host.spin_once(0.02)
        # the bag's own reader of /diagnostics takes its copies too: until quiet
        quiet_since, last = time.monotonic(), time.monotonic() + 1.0
        while time.monotonic() - quiet_since < DRAIN_QUIET_S and time.monotonic() < last:
            host.spin_once(0.02)
            quiet_since = max(quiet_since, recorder.last_message_monotonic)

    # -- the end ----------------------------------------------------------------------------

    def _stop(self, host, recorder: Recorder | None) -> None:
        if host is not None:
            host.stop()
        if recorder is not None:
            recorder.release_held()
            recorder.flush()

    def _finish(self, outcome: Outcome, recorder: Recorder | None, host) -> RunResult:
        facts = self.facts
        facts.finished_utc = dt.datetime.now(dt.timezone.utc)
        facts.wall_time_s = time.monotonic() - self.started_monotonic
        facts.phases_s = self._phases(recorder)
        usage = resource.getrusage(resource.RUSAGE_SELF)
        facts.orchestrator_cpu_s = usage.ru_utime + usage.ru_stime
        if recorder is not None:
            self._tick_facts(recorder)
            facts.records = {t: {'type': recorder.types[t], 'csv': s.path.relative_to(self.out).as_posix(),
                                 'rows': s.rows, 'durability': recorder.durability[t]}
                             for t, s in recorder.sinks.items()}
            facts.bags = recorder.bag_summaries()
            facts.warnings = list(self.spec.warnings) + recorder.warnings()
            facts.health = dict(recorder.health)
            missing = [n.name for n in self.spec.nodes if n.name not in recorder.health
                       and _reports_health(n)]
            if missing and outcome.ok:
                facts.warnings.append(f"no health counts (/diagnostics) from {', '.join(missing)}")
        if host is not None:
            facts.nodes = host.node_records()
        self.progress.finish()
        if self.spec.figures and recorder is not None:
            outcome = self._figures(recorder, outcome)
        if not outcome.ok and outcome.log_node and host is not None:
            outcome = supervise.with_exit_reason(outcome, host.log_tail(outcome.log_node, EXIT_REASON_LINES),
                                                 host.exit_code(outcome.log_node))
            facts.log_tail = host.log_tail(outcome.log_node)
        if recorder is not None:
            recorder.close()
        code = supervise.exit_code(outcome)
        document = results_mod.build(self.spec, facts, outcome, code)
        results_mod.write(self.out / 'results.json', document)
        return RunResult(run_dir=self.out, results=document, exit_code=code)

    def _tick_facts(self, recorder: Recorder) -> None:
        self.facts.sim_time_s = _sim_s(recorder)
        self.facts.ticks = _ticks(recorder)
        if recorder.first_tick_monotonic and recorder.last_tick_monotonic:
            span = recorder.last_tick_monotonic - recorder.first_tick_monotonic
            self.facts.ticking_wall_s = span if span > 0 else None

    def _phases(self, recorder: Recorder | None) -> dict[str, float | None]:
        """Wall seconds of start-up (to the clock's resume), ticking and shutting down."""
        now, start = time.monotonic(), self.started_monotonic
        first = recorder.first_tick_monotonic if recorder else None
        last = recorder.last_tick_monotonic if recorder else None
        return {'startup': None if self.clock_started is None else self.clock_started - start,
                'ticking': None if first is None else last - first,
                'shutdown': None if last is None else now - last}

    def _figures(self, recorder: Recorder, outcome: Outcome) -> Outcome:
        """The scenario's figures of what was recorded, for a failed run too (what was flown up to the
        failure); a figures function that raises fails an ok run, and leaves a failed one's reason as it is."""
        started = time.monotonic()
        self.progress.note(f"figures: computing ({self.spec.figures})")
        try:
            figures = figures_function(self.spec.figures)(self.out, recorder.records())
            if not isinstance(figures, dict):
                raise TypeError(f'returned {type(figures).__name__}, not a dict')
            self.facts.figures = figures
            self.progress.note(f'figures: done in {time.monotonic() - started:.1f} s')
            return outcome
        except (Exception, ScenarioError) as exc:  # noqa: BLE001 - reported, not raised
            traceback.print_exc()
            if not outcome.ok:
                self.facts.figures = {'error': f'figures of the failed run could not be computed: {exc!r}'}
                return outcome
            return Outcome(False, 'scenario.figures', f"figures '{self.spec.figures}' failed: "
                           f'{exc!r}', supervise.FIGURES)


def _reports_health(node) -> bool:
    """gnc nodes built on gnc_sim.health: every node of the graph's packages (the sim clock and
    the demo graph's too)."""
    return True


def _sim_s(recorder: Recorder) -> float | None:
    """Sim time reached [s]: the newest tick the recorder saw or the clock reported."""
    seen = recorder.last_tick_ns
    stamp = (recorder.status or {}).get('stamp')
    if recorder.status and recorder.status.get('ticks'):
        reported = int(stamp['sec']) * 1_000_000_000 + int(stamp['nanosec'])
        seen = reported if seen is None else max(seen, reported)
    return None if seen is None else seen / 1e9


def _ticks(recorder: Recorder) -> int:
    """Ticks published: the clock's count, at least the ticks the recorder saw."""
    return max(int((recorder.status or {}).get('ticks') or 0), recorder.ticks_seen)


__all__ = ['RunResult', 'run_scenario', 'ClockSpec']
