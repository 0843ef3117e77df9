"""One scenario run through the orchestrator, as a user runs it, for the benchmarks
(bench/mission.py, bench/rendezvous.py): its results.json, its stderr, and what ``read`` takes from
its run folder before the temporary folder goes."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable


def run_scenario(scenario: str, args: list[str], read: Callable[[Path], Any], label: str,
                 timeout_s: float, prefix: str = 'bench-run-') -> tuple[dict, str, Any]:
    """``python -m gnc_sim.orchestrator run SCENARIO --out TMP ARGS``; (results, stderr, read(out)).
    RuntimeError (naming ``label``, the exit code and the last stderr line) unless the run is ok."""
    with tempfile.TemporaryDirectory(prefix=prefix) as folder:
        out = Path(folder) / 'run'
        command = [sys.executable, '-m', 'gnc_sim.orchestrator', 'run', scenario, '--out', str(out), *args]
        proc = subprocess.run(command, capture_output=True, text=True, timeout=timeout_s)
        results_file = out / 'results.json'
        results = json.loads(results_file.read_text()) if results_file.exists() else {}
        if proc.returncode != 0 or results.get('status') != 'ok':
            tail = (proc.stderr.strip().splitlines() or [''])[-1]
            raise RuntimeError(f'{label} failed with exit code {proc.returncode}: {tail}')
        return results, proc.stderr, read(out)
