"""The run's output folder: created only once the scenario is valid (no rclpy).

Layout (docs/results.md)::

    <run>/results.json          the outcome (written at the end, also on failure)
    <run>/scenario.yaml         the scenario as run (seed applied)
    <run>/params/<node>.yaml    each node's params file (its own section, the /** names it declares, use_sim_time, seed)
    <run>/<topic>.csv           one per recorded topic ('/demo/x' -> demo__x.csv)
    <run>/logs/<node>.log       each node's stdout and stderr
    <run>/logs/ros/             ROS_LOG_DIR of every node
    <run>/fastdds.xml           Fast DDS profile of the run (gnc_sim.fastdds_profile; unless the user set one)
    <run>/run.env               the run's ROS environment (domain, discovery), written at the start
                                (``source env.sh <run>`` gives a shell on the running graph)
"""

from __future__ import annotations

import datetime as dt
import os
from pathlib import Path

from gnc_sim import fastdds_profile

from .scenario import RECORDER_NAME, Scenario, dump_yaml, load_yaml


PROFILES_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'
WORKSPACE_PROFILE = Path('tools') / 'fastdds-discovery.xml'   # under $GNC_ROOT: what env.sh exports


def users_own_profile() -> str | None:
    """The Fast DDS profile file set in the environment, if it is not the workspace's own (env.sh's
    default, which the run's profile replaces): a user's profile is left in force."""
    value = os.environ.get(PROFILES_ENV)
    root = os.environ.get('GNC_ROOT')
    if not value or (root and Path(value).resolve() == (Path(root) / WORKSPACE_PROFILE).resolve()):
        return None
    return value


class RunDirError(ValueError):
    """The output folder cannot be used (names the --out value)."""


def utc_stamp(now: dt.datetime | None = None) -> str:
    """'20261212T055700Z' (UTC, second resolution)."""
    now = now or dt.datetime.now(dt.timezone.utc)
    return now.strftime('%Y%m%dT%H%M%SZ')


def default_run_dir(scenario: Scenario, root: Path | None = None) -> Path:
    """``$GNC_ROOT/runs/<scenario>-<UTC timestamp>``, with a suffix if that exists already."""
    base = Path(root or os.environ.get('GNC_ROOT') or Path.cwd()) / 'runs'
    stem = f'{scenario.name}-{utc_stamp()}'
    candidate, n = base / stem, 1
    while candidate.exists():
        n += 1
        candidate = base / f'{stem}-{n}'
    return candidate


def check_out_dir(out: Path) -> None:
    """An --out folder must not exist yet or be empty (a run never overwrites another)."""
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise RunDirError(f"--out {out}: exists and is not an empty folder (a run never "
                          'overwrites another; choose a new folder)')


def create(scenario: Scenario, out: Path) -> dict[str, Path]:
    """Make the folder, write scenario.yaml and params/<node>.yaml; -> {node: params file}."""
    check_out_dir(out)
    (out / 'params').mkdir(parents=True, exist_ok=True)
    (out / 'logs' / 'ros').mkdir(parents=True, exist_ok=True)
    header = f'# Scenario {scenario.name!r} as run, from {scenario.path}\n'
    (out / 'scenario.yaml').write_text(header + dump_yaml(scenario.document, sort_keys=False))
    if users_own_profile() is None:      # the profile with this scenario's delivered topics
        (out / 'fastdds.xml').write_text(fastdds_profile.profile_xml(scenario.delivered_topics))
    files = {}
    for name in [n.name for n in scenario.nodes] + [RECORDER_NAME]:
        path = params_path(out, name)
        document = {name: {'ros__parameters': scenario.node_params(name)}}
        path.write_text(dump_yaml(document, sort_keys=False))
        files[name] = path
    return files


def params_path(out: Path, node: str) -> Path:
    return Path(out) / 'params' / f'{node}.yaml'


def node_parameters(out: Path, node: str) -> dict:
    """The ``ros__parameters`` a node of the run in ``out`` was started with ({} if none).

    For a scenario's figures function, which gets the run folder: the values as run, with the
    seed and every default the scenario filled in.
    """
    path = params_path(out, node)
    if not path.exists():
        return {}
    document = load_yaml(path.read_text()) or {}
    section = document.get(node) or {}
    return section.get('ros__parameters') or {}


def log_path(out: Path, node: str) -> Path:
    return out / 'logs' / f'{node}.log'


RUN_ENV = 'run.env'


def write_run_env(out: Path, domain_id: int, profiles_file: str | None) -> Path:
    """``<run>/run.env``: shell assignments that put a shell on the run's ROS domain while it runs."""
    lines = [f'export ROS_DOMAIN_ID={int(domain_id)}', 'export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST']
    if profiles_file:
        lines.append(f"export {PROFILES_ENV}='{profiles_file}'")
    path = out / RUN_ENV
    path.write_text('# Written by the gnc orchestrator at the start of the run: source env.sh <this folder>\n'
                    + '\n'.join(lines) + '\n')
    return path
