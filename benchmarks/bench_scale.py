"""Throughput of experiments: 100 runs serially, in 2 local worker processes, and as Ray tasks on a
local 2-CPU cluster (`ray start --head`, loopback), side by side in one process, the same runs each time.

Each engine's elapsed time includes its start-up (spawning the workers, joining the cluster); the JSON
of the three must be identical apart from the wall-clock fields.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

from dmptamp.config import Config
from dmptamp.experiments.engines.execution import execute
from dmptamp.experiments.engines.parallel import Processes, Ray, Serial
from dmptamp.experiments.spec import ExperimentSpec
from dmptamp.experiments.training import train

RUNS = 100
TARGET = 1.7   # speed-up with 2 workers on 2 cores


def _clockless(data: object) -> object:
    if isinstance(data, dict):
        return {k: _clockless(v) for k, v in data.items()
                if k != "seconds" and not k.endswith("_s") and k != "motion_s_median_per_action"}
    if isinstance(data, list):
        return [_clockless(v) for v in data]
    return data


def _cluster(home: Path) -> tuple[str, dict[str, str]]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = dict(os.environ, RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0", HOME=str(home))
    subprocess.run([str(Path(sys.executable).parent / "ray"), "start", "--head", "--node-ip-address=127.0.0.1",
                    f"--port={port}", "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats"],
                   env=env, check=True, capture_output=True)
    return f"127.0.0.1:{port}", env


def main() -> None:
    policy = train(Config(), seed=0).policy
    spec = ExperimentSpec.of(runs=RUNS, seed=0)
    cores = os.cpu_count() or 1
    print(f"{RUNS} runs of §3.4 (3×3 grid, 8 cubes), seed 0, on {cores} cores; elapsed time includes start-up")
    results = {}
    with tempfile.TemporaryDirectory() as home:
        address, env = _cluster(Path(home))
        saved = dict(os.environ)
        try:
            os.environ.update(env)
            for name, engine in (("serial", Serial()), ("2 local workers", Processes(2)),
                                 ("Ray, local 2-CPU cluster", Ray(address))):
                outcome = execute(policy, spec, engine=engine)
                results[name] = outcome
                print(f"  {name:<26} {outcome.elapsed_s:7.1f} s   {RUNS / outcome.elapsed_s:5.2f} runs/s")
        finally:
            os.environ.clear()
            os.environ.update(saved)
            subprocess.run([str(Path(sys.executable).parent / "ray"), "stop", "--force"], env=env, capture_output=True)
    base = results["serial"]
    same = all(_clockless(o.data) == _clockless(base.data) for o in results.values())
    print(f"  identical JSON (wall-clock fields aside): {same}")
    for name, outcome in results.items():
        if name != "serial":
            ratio = base.elapsed_s / outcome.elapsed_s
            verdict = f" (target ≥ {TARGET}×: {'met' if ratio >= TARGET else 'NOT met'})" if "local" in name else ""
            print(f"  {name}: {ratio:.2f}× the serial throughput{verdict}")
    per_core = RUNS / results["2 local workers"].elapsed_s / 2
    print(f"  {per_core:.2f} runs/s per core with 2 workers: a 64-core cluster at that rate runs "
          f"{per_core * 64:.0f} runs/s, {per_core * 64 * 3600:,.0f} an hour")
