"""`dmptamp report`: one self-contained page of a real (small) run, opened in headless Chromium."""

from __future__ import annotations

import io
import json
import re
import subprocess
import sys
import time

import numpy as np
import pytest
from PIL import Image

import dmptamp.sim  # noqa: F401  (first: it sets MUJOCO_GL=egl before MuJoCo loads)
from dmptamp.errors import InputError
from dmptamp.experiments.rearrangement import run_experiment, to_json
from dmptamp.experiments.reporting.report import FIGURES, settings_section, summary_section, write_report
from dmptamp.experiments.reporting.run_figures import run_figures
from dmptamp.experiments.spec import ExperimentSpec
from dmptamp.io import write_json
from dmptamp.sim import Simulation
from dmptamp.sim.render import VideoRecorder
from dmptamp.world.grid import Layout, random_task
from headless_chromium import Chromium, available
from needs import missing


@pytest.fixture(scope="module")
def results(tmp_path_factory, reduced_policy):
    """run.json and the run's figures of one §3.4 task."""
    d = tmp_path_factory.mktemp("run")
    spec = ExperimentSpec.of(runs=1, seed=3)
    runs = run_experiment(reduced_policy, spec)
    write_json(d / "run.json", to_json(spec, runs))
    run_figures(runs, d / "figures", vary_sizes=spec.source.vary_sizes)
    return d


@pytest.fixture(scope="module")
def run_dir(results):
    """`results` and a four-frame video of its scene (offscreen rendering: EGL)."""
    d = results
    layout = Layout()
    state, _ = random_task(layout.grid, 8, np.random.default_rng(0))
    recorder = VideoRecorder(d / "run1.mp4", fps=10, width=320, height=240, progress=False)
    try:
        Simulation(layout, state, recorder=recorder).hold(0.3)
    except InputError as exc:
        missing("EGL (offscreen rendering for the video)", str(exc))
    finally:
        recorder.close()
    return d


def test_the_report_embeds_everything_and_every_image_loads_in_chromium(run_dir):
    if not available():
        missing("chromium and chromium-driver", "not on PATH")
    page = write_report(run_dir)
    html = page.read_text(encoding="utf-8")
    assert re.findall(r'(?:src|href)="(?!data:)', html) == []          # self-contained: nothing to fetch
    pngs = sorted((run_dir / "figures").glob("*.png"))
    assert len(pngs) == 5 and all(p.stem in FIGURES for p in pngs)
    assert "pickplace actions" in html and "The thesis' numbers are for its own set-up" in html   # 1 run
    assert "<h2>Settings</h2>" in html and "random tasks" in html and "gripper" in html
    with Chromium() as browser:
        browser.open(page)
        images = browser.run("return Array.from(document.images).map(i => [i.alt, i.complete, i.naturalWidth])")
        assert sorted(alt for alt, _, _ in images) == [p.stem for p in pngs]
        assert all(complete and width > 100 for _, complete, width in images), images
        for _ in range(50):
            video = browser.run("const v = document.querySelector('video'); return [v.readyState, v.videoWidth];")
            if video[0] >= 1:
                break
            time.sleep(0.1)
        assert video == [video[0], 320] and video[0] >= 1
        shot = Image.open(io.BytesIO(browser.screenshot()))
    shot.save(run_dir / "screenshot.png")
    assert shot.size[0] >= 1000 and np.asarray(shot.convert("L")).std() > 20


def run_cli(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "dmptamp.cli", *argv], capture_output=True, text=True, check=False)


def test_a_bad_run_directory_is_one_line_and_exit_2(tmp_path):
    absent = run_cli("report", str(tmp_path / "none"))
    (tmp_path / "run.json").write_text("{not json")
    corrupt = run_cli("report", str(tmp_path))
    odd_dir = tmp_path / "odd"
    odd_dir.mkdir()
    (odd_dir / "run.json").write_text('{"totals": {}, "runs": [1]}')
    odd = run_cli("report", str(odd_dir))
    for done in (absent, corrupt, odd):
        assert done.returncode == 2 and done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert "not a directory" in absent.stderr and "cannot read" in corrupt.stderr
    assert "is not the JSON of 'dmptamp run'" in odd.stderr


def test_the_thesis_numbers_stand_beside_a_run_of_its_own_set_up():
    totals = {"runs": 20, "actions": 157, "succeeded": 157, "first_attempt": 157, "collisions": 0,
              "tasks_completed": 20, "distinct_shapes": 80, "tracking_max_mm": 0.7}
    run = {"totals": totals, "grid": {"rows": 3, "cols": 3, "cubes": 8}, "runs": []}
    for vary, shapes in ((False, 25), (True, 76)):
        cells = re.findall(r"<td[^>]*>([^<]*)</td>", summary_section(dict(run, vary_sizes=vary)))
        assert cells[cells.index("distinct (r_c, r_L) shapes") + 1: cells.index("distinct (r_c, r_L) shapes") + 3] \
            == ["80", str(shapes)]
        assert cells[cells.index("pickplace actions") + 1: cells.index("pickplace actions") + 3] == ["157", "159"]


def test_figures_beside_run_json_are_embedded_and_counted(results, tmp_path):
    run_dir = results
    flat = tmp_path / "flat"
    flat.mkdir()
    (flat / "run.json").write_bytes((run_dir / "run.json").read_bytes())
    for png in (run_dir / "figures").glob("*.png"):                    # `run --figures DIR` beside run.json
        (flat / png.name).write_bytes(png.read_bytes())
    done = run_cli("report", str(flat))
    assert done.returncode == 0, done.stderr
    assert "embedded 5 figure(s)" in done.stderr
    html = (flat / "report.html").read_text(encoding="utf-8")
    assert html.count("data:image/png;base64,") == 5


def test_a_run_directory_without_figures_gets_a_warning(results, tmp_path):
    run_dir = results
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "run.json").write_bytes((run_dir / "run.json").read_bytes())
    done = run_cli("report", str(bare))
    assert done.returncode == 0 and "warning: no figures" in done.stderr
    assert "No figures in this run directory" in (bare / "report.html").read_text(encoding="utf-8")


def test_the_actions_table_has_one_row_per_action_of_each_run(results, tmp_path):
    """Each run's table under "Per action": a header and then exactly its actions, numbered, in order."""
    data = json.loads((results / "run.json").read_text())
    first = data["runs"][0]
    assert len(first["actions"]) >= 3
    second = dict(first, actions=first["actions"][:-2], completed=False, reason="stopped")   # two runs, unequal
    data["runs"] = [first, second]
    (tmp_path / "run.json").write_text(json.dumps(data))
    html = write_report(tmp_path).read_text(encoding="utf-8")
    tables = re.findall(r"<details[^>]*>.*?</details>", html.split("<h2>Per action</h2>", 1)[1], flags=re.S)
    assert len(tables) == 2
    for run, table in zip(data["runs"], tables, strict=True):
        rows = re.findall(r"<tr>(.*?)</tr>", table, flags=re.S)
        assert rows[0].startswith("<th>action</th>") and len(rows) == 1 + len(run["actions"])
        firsts = [re.match(r"<td>(.*?)</td>", row).group(1) for row in rows[1:]]
        assert firsts == [f"{i}. {a['action']}" for i, a in enumerate(run["actions"], start=1)]
        assert f"/{len(run['actions'])} succeeded" in table


HOSTILE = '<script>window.pwned = 1</script><img src=x onerror="window.pwned = 2">'


def hostile_run_dir(tmp_path):
    """A run.json whose every field the report shows carries markup (as a crafted file would)."""
    run = {"seed": HOSTILE, "robot": HOSTILE, "planner": HOSTILE, "vary_sizes": False,
           "grid": {"rows": HOSTILE, "cols": HOSTILE, "cubes": HOSTILE},
           "totals": {"runs": HOSTILE, "actions": HOSTILE, "faults_injected": HOSTILE, "faults_detected": HOSTILE,
                      "faults_recovered": HOSTILE, "tracking_max_mm": HOSTILE, "constraints": HOSTILE,
                      "no_grounded_plan": HOSTILE},
           "runs": [{"plan_length": HOSTILE, "replans": HOSTILE, "completed": False, "reason": HOSTILE,
                     "cube_size": {"L": HOSTILE, "H": HOSTILE},
                     "constraints": [{"action": HOSTILE, "while": [HOSTILE], "reason": HOSTILE}, HOSTILE],
                     "actions": [{"action": HOSTILE, "success": False, "failure": HOSTILE, "exec_s": HOSTILE,
                                  "pick": {"r_c": HOSTILE}, "place": {"r_L": HOSTILE},
                                  "tracking": {"max_mm": HOSTILE}}]}]}
    tower = {"totals": {"actions": HOSTILE, "worst_offset_mm": HOSTILE},
             "runs": [{"actions": [{"action": HOSTILE, "success": False, "failure": HOSTILE}],
                       "constraints": [{"action": HOSTILE, "while": [HOSTILE], "reason": HOSTILE}, HOSTILE]}]}
    d = tmp_path / "hostile"
    d.mkdir()
    (d / "run.json").write_text(json.dumps(run), encoding="utf-8")
    (d / "tower.json").write_text(json.dumps(tower), encoding="utf-8")   # the demo's stacking run, crafted too
    return d


def test_a_hostile_run_json_is_shown_as_text_and_runs_no_script(tmp_path):
    page = write_report(hostile_run_dir(tmp_path))
    html = page.read_text(encoding="utf-8")
    assert "<script" not in html and "<img" not in html and "&lt;script&gt;" in html
    assert "A tower" in html and html.count("Constraints fed back from motion") == 2   # the grid run's, the tower's
    assert "constraints fed back from motion / runs with no plan that grounds" in html
    if not available():
        missing("chromium and chromium-driver", "not on PATH")
    with Chromium() as browser:
        browser.open(page)
        assert browser.run("return [window.pwned === undefined, document.scripts.length, document.images.length]") \
            == [True, 0, 0]


def test_the_report_embeds_no_linked_file(tmp_path, results):
    """A link in figures/ (or a video link) to a file outside the run directory is left out, not embedded."""
    d = tmp_path / "linked"
    (d / "figures").mkdir(parents=True)
    (d / "run.json").write_bytes((results / "run.json").read_bytes())
    secret = tmp_path / "secret.png"
    secret.write_bytes((next((results / "figures").glob("*.png"))).read_bytes())
    (d / "figures" / "tracking.png").symlink_to(secret)
    (d / "run1.mp4").symlink_to(secret)
    html = write_report(d).read_text(encoding="utf-8")
    assert "data:image/png" not in html and "<video" not in html


def test_the_report_says_what_ran_and_names_the_thesis_only_for_its_own_set_up(results):
    """Every run was once "Results next to the thesis, §3.4 (equal cubes)", and the task, pitch, grasp, robot and
    dynamic settings and totals went unsaid."""
    run = json.loads((results / "run.json").read_text())
    run.update(task="my-task.toml", pitch=[0.1, 0.065], grasp="fixed", robot="panda",
               dynamic={"kinds": ["intruder"], "rate": 0.5, "reactive": False, "detour": True})
    run["totals"].update(events=3, contacts=2, robot_caused_contacts=2, min_separation_m=0.0, detours=0)
    settings, summary = settings_section(run), summary_section(run)
    for words in ("my-task.toml", "0.1 × 0.065", "fixed", "panda", "intruder at 0.5 per action, reactive off"):
        assert words in settings
    assert "<h2>Results</h2>" in summary and "§3.4" not in summary
    assert "dynamic events" in summary and "2 (2)" in summary
    twenty = dict(run, task=None, pitch=[0.1, 0.15], grid={"rows": 3, "cols": 3, "cubes": 8})
    twenty["totals"] = dict(run["totals"], runs=20)
    assert "Results next to the thesis, §3.4 (equal cubes)" in summary_section(twenty)



def test_a_sweep_directory_gets_a_page_of_its_cells(tmp_path):
    """`dmptamp report` could not read a sweep's directory (issue 25): its cells now make one page, escaped."""
    cells = [{"cell": "cell-01", "settings": {"faults": 0.0}, "runs": 20, "actions": 167, "success_rate": 1.0,
              "success_ci95": [1.0, 1.0], "completion_rate": 1.0, "completion_ci95": [0.84, 1.0], "collisions": 0,
              "faults_detected": 0, "faults_injected": 0, "seconds_per_run": 1.97, "seconds_ci95": None},
             {"cell": HOSTILE, "settings": {HOSTILE: HOSTILE}, "runs": HOSTILE}]
    (tmp_path / "summary.json").write_text(json.dumps({"spec": "s.toml", "runs_per_cell": 20, "seed": 0,
                                                       "vary": {"faults": [0.0]}, "base": {}, "cells": cells}))
    html = write_report(tmp_path).read_text(encoding="utf-8")
    assert "cell-01" in html and "faults = 0.0" in html and "100.0 % (100.0%–100.0%)" in html
    assert "<script" not in html and "&lt;script&gt;" in html


def test_a_sweep_summary_of_another_shape_is_one_line(tmp_path):
    """A summary.json whose cells are not a sweep's: an AttributeError's traceback before; no page is written."""
    (tmp_path / "summary.json").write_text(json.dumps({"cells": [{"settings": "abc"}]}))
    with pytest.raises(InputError, match="is not the summary of `dmptamp sweep` .*rerun the sweep"):
        write_report(tmp_path)
    assert not (tmp_path / "report.html").exists()
