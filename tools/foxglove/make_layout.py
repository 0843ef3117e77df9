#!/usr/bin/env python3
"""Writes the Foxglove layouts of the mission's live view (docs/foxglove.md).

    python tools/foxglove/make_layout.py            # (re)write the two files beside this script
    python tools/foxglove/make_layout.py --check    # exit 1 if a committed file differs

The panels' configurations are built with the config classes of ``foxglove.layouts`` (the
maintained SDK's model of each panel's settings, so the field names are the app's), then written
twice:

* ``mission-layout.json``: the app's layout file (Layouts > Import from file): ``configById``
  (panel id ``Type!name`` -> config), a ``layout`` tree of splits (``first``, ``second``,
  ``direction``, ``splitPercentage``), ``globalVariables``, ``userNodes``, ``playbackConfig``;
* ``mission-layout.sdk.json``: the same panels as a ``foxglove.layouts.Layout`` (``version`` 1,
  ``content``), the SDK's own format (its notebook viewer and layout API).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
APP_FILE = HERE / 'mission-layout.json'
SDK_FILE = HERE / 'mission-layout.sdk.json'
# Derived topics published by the live view (gnc_sim.orchestrator.live): |omega|, relative state, scene.
RATE = '/live/attitude/state/rate'
RELATIVE = '/live/relative'
SCENE = '/live/orbit_scene'
SCENE_FRAME = 'eci_km'


def _series(path: str, label: str, colour: str, line: bool = True):
    import foxglove.layouts as fl
    # receiveTime is the message's log time, which the live view sets to the sim stamp.
    return fl.PlotSeries(value=path, label=label, color=colour, enabled=True,
                         timestamp_method='receiveTime', show_line=line)


def _xyz(path: str, unit: str, line: bool = True) -> list:
    return [_series(f'{path}.{axis}', f'{axis} [{unit}]', colour, line)
            for axis, colour in zip('xyz', ('#f87171', '#4ade80', '#60a5fa'))]


def panels() -> list[tuple[str, str, Any]]:
    """(app panel id, SDK panel class name, SDK panel) of every panel, in reading order."""
    import foxglove.layouts as fl

    def plot(series, y_label, title):
        return fl.PlotPanel(title=title, config=fl.PlotConfig(
            paths=series, y_axis_label=y_label, show_legend=True, legend_display='floating',
            x_axis_val='timestamp', is_synced=True))

    scene = fl.ThreeDeePanel(title='orbits (ECI, km)', config=fl.ThreeDeeConfig(
        follow_tf=SCENE_FRAME, follow_mode='follow-none',
        camera_state=fl.ThreeDeeCameraState(distance=40000.0, perspective=True, phi=60.0,
                                            theta_offset=45.0, target=(0.0, 0.0, 0.0),
                                            near=10.0, far=1.0e6),
        topics={SCENE: fl.BaseRendererSceneUpdateTopicSettings(visible=True)}))
    return [
        ('3D!orbits', 'ThreeDeePanel', scene),
        ('RawMessages!phase', 'RawMessagesPanel', fl.RawMessagesPanel(
            title='mission phase', config=fl.RawMessagesConfig(topic_path='/mission/phase',
                                                               default_expanded=True))),
        ('TopicGraph!graph', 'TopicGraphPanel', fl.TopicGraphPanel(title='node graph')),
        ('Plot!omega', 'PlotPanel', plot([_series(f'{RATE}.omega_norm_radps', '|omega|',
                                                  '#fbbf24')], 'rad/s', '|omega| (body rate)')),
        ('Plot!distance', 'PlotPanel', plot([_series(f'{RELATIVE}.distance_m', 'distance',
                                                     '#a78bfa')], 'm', 'distance to the target')),
        ('Plot!dipole', 'PlotPanel', plot(_xyz('/attitude/dipole_command.dipole_body_am2',
                                               'A m^2'), 'A m^2', 'dipole command (body)')),
        ('Plot!impulse', 'PlotPanel', plot(_xyz('/servicer/impulse_command.delta_v_eci_mps',
                                                'm/s', line=False), 'm/s',
                                           'impulse commands (ECI delta v)')),
    ]


def _config(panel) -> dict[str, Any]:
    """An SDK panel's config as the app stores it, with the panel's title (app key
    ``foxglovePanelTitle``)."""
    body = json.loads(panel.to_json())
    config = body.get('config', {})
    if body.get('title'):
        config['foxglovePanelTitle'] = body['title']
    return config


def _split(ids: list[str], direction: str) -> Any:
    """A mosaic tree showing ``ids`` in equal shares along ``direction``."""
    if len(ids) == 1:
        return ids[0]
    return {'first': ids[0], 'second': _split(ids[1:], direction), 'direction': direction,
            'splitPercentage': round(100.0 / len(ids), 3)}


def app_layout() -> dict[str, Any]:
    """The app's layout file: on the left the scene above the phase and the node graph, on the
    right the four plots."""
    items = panels()
    ids = [panel_id for panel_id, _, _ in items]
    left = {'first': ids[0], 'second': _split(ids[1:3], 'row'), 'direction': 'column',
            'splitPercentage': 70.0}
    return {'configById': {panel_id: _config(panel) for panel_id, _, panel in items},
            'globalVariables': {}, 'userNodes': {}, 'playbackConfig': {'speed': 1.0},
            'layout': {'first': left, 'second': _split(ids[3:], 'column'), 'direction': 'row',
                       'splitPercentage': 50.0}}


def sdk_layout() -> dict[str, Any]:
    """The same panels as a foxglove.layouts.Layout."""
    import foxglove.layouts as fl
    items = [panel for _, _, panel in panels()]
    below = fl.SplitContainer(direction='row', items=[fl.SplitItem(content=p) for p in items[1:3]])
    left = fl.SplitContainer(direction='column', items=[
        fl.SplitItem(proportion=7, content=items[0]), fl.SplitItem(proportion=3, content=below)])
    right = fl.SplitContainer(direction='column',
                              items=[fl.SplitItem(content=p) for p in items[3:]])
    layout = fl.Layout(content=fl.SplitContainer(direction='row', items=[
        fl.SplitItem(content=left), fl.SplitItem(content=right)]))
    return json.loads(layout.to_json())


def texts() -> dict[Path, str]:
    return {path: json.dumps(document, indent=2) + '\n'
            for path, document in ((APP_FILE, app_layout()), (SDK_FILE, sdk_layout()))}


def main(argv: list[str] | None = None) -> int:
    args = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    args.add_argument('--check', action='store_true', help='compare, do not write')
    check = args.parse_args(argv).check
    stale = []
    for path, text in texts().items():
        if check:
            if not path.exists() or path.read_text() != text:
                stale.append(path.name)
        else:
            path.write_text(text)
            print(f'wrote {path}')
    if stale:
        print(f'out of date (run {Path(__file__).name}): {", ".join(stale)}', file=sys.stderr)
    return 1 if stale else 0


if __name__ == '__main__':
    sys.exit(main())
