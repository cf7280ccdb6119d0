"""`dmptamp run` end to end at the command line: the same seed gives the same JSON, each documented exit
code (README, Exit codes) for what it means, and the 100-cell limit on grids."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from dmptamp.errors import InputError
from dmptamp.world.grid import MAX_CELLS, check_grid_size
from test_hostile_input import cli

SWAP = Path(__file__).resolve().parents[1] / "examples" / "swap.toml"




def one_error_line(err: str) -> str:
    lines = err.splitlines()
    assert lines and lines[-1].startswith("dmptamp: error: ") and "Traceback" not in err, err
    return lines[-1]


@pytest.fixture(scope="module")
def policy_path(tmp_path_factory, reduced_policy) -> Path:
    return reduced_policy.save(tmp_path_factory.mktemp("policy") / "policy.npz")


def wall_clock(key: str) -> bool:
    """The fields that measure wall-clock time: `seconds` and the keys ending in `_s` (and the one time whose
    name does not end so, `motion_s_median_per_action`)."""
    return key == "seconds" or key.endswith("_s") or key == "motion_s_median_per_action"


def without_wall_clock(data):
    if isinstance(data, dict):
        return {k: without_wall_clock(v) for k, v in data.items() if not wall_clock(k)}
    if isinstance(data, list):
        return [without_wall_clock(v) for v in data]
    return data


@pytest.mark.slow
def test_the_same_seed_gives_the_same_json_in_two_fresh_processes(policy_path):
    """Two interpreters, started side by side, run the same seeded experiment (with faults, so the injector's
    stream is in it too): their JSON differs only in wall-clock times."""
    argv = [sys.executable, "-m", "dmptamp.cli", "run", "--runs", "2", "--seed", "4", "--faults", "0.3",
            "--policy", str(policy_path), "--json", "-"]
    procs = [subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ))
             for _ in range(2)]
    done = [(p.communicate(timeout=300), p.returncode) for p in procs]
    (out_a, err_a), code_a = done[0]
    (out_b, _), code_b = done[1]
    assert code_a == code_b and code_a in (0, 1), err_a
    a, b = json.loads(out_a), json.loads(out_b)
    assert without_wall_clock(a) == without_wall_clock(b)
    actions = [x for r in a["runs"] for x in r["actions"]]
    assert a["seed"] == 4 and len(a["runs"]) == 2 and len(actions) >= 8
    assert all(x["tracking"] is not None or not x["success"] for x in actions)   # the physics' own numbers compared
    kept = without_wall_clock(a)["totals"]
    assert {"actions", "succeeded", "collisions", "faults_injected", "tracking_max_mm"} <= set(kept)
    assert not {"task_s", "exec_s", "wall_s", "motion_s_median_per_action", "motion_median_per_action_s"} & set(kept)


def test_exit_code_0_when_every_action_succeeds(policy_path):
    code, out, _ = cli("run", "--task", str(SWAP), "--policy", str(policy_path))
    assert code == 0 and "tasks completed" in out


def test_exit_code_1_when_a_task_is_not_completed(policy_path, tmp_path):
    """Someone takes a cube off the table after the first action: the goal needs it, the run ends unfinished."""
    code, _, err = cli("run", "--runs", "1", "--faults", "1", "--fault-kinds", "remove", "--policy", str(policy_path),
                       "--json", str(tmp_path / "run.json"))
    data = json.loads((tmp_path / "run.json").read_text())
    assert data["totals"]["tasks_completed"] == 0 and data["totals"]["faults_injected"] >= 1
    assert "is no longer on the table" in data["runs"][0]["reason"] and "FAILED" in err
    assert code == 1


def test_exit_code_2_for_a_grid_of_more_than_100_cells(policy_path, tmp_path):
    assert MAX_CELLS == 100
    check_grid_size(10, 10)
    for rows, cols in ((10, 11), (101, 1)):
        with pytest.raises(InputError, match=f"has {rows * cols} cells; the planners handle at most 100"):
            check_grid_size(rows, cols)
    code, _, err = cli("run", "--rows", "11", "--cols", "10", "--policy", str(policy_path))
    assert code == 2 and "a 11×10 grid has 110 cells; the planners handle at most 100" in one_error_line(err)
    # 10 × 10 passes the limit: the same command then fails only on its unwritable --json, before simulating
    folder = tmp_path / "a-folder"
    folder.mkdir()
    code, _, err = cli("run", "--rows", "10", "--cols", "10", "--policy", str(policy_path), "--json", str(folder))
    assert code == 2 and "cannot write" in one_error_line(err)
    big = tmp_path / "big.toml"
    big.write_text('[grid]\nrows = 11\ncols = 10\n[initial]\ncell11 = "cube1"\n[goal]\ncell12 = "cube1"\n')
    code, _, err = cli("run", "--task", str(big), "--policy", str(policy_path))
    assert code == 2 and "110 cells" in one_error_line(err)


def test_exit_code_3_when_no_plan_exists(policy_path, tmp_path):
    full = tmp_path / "full.toml"
    full.write_text('[grid]\nrows = 1\ncols = 2\n[initial]\ncell11 = "cube1"\ncell12 = "cube2"\n'
                    '[goal]\ncell11 = "cube2"\ncell12 = "cube1"\n')
    code, _, err = cli("run", "--task", str(full), "--policy", str(policy_path))
    assert code == 3 and "no cube can move" in one_error_line(err)


def test_a_reader_that_goes_away_keeps_the_exit_code(policy_path):
    """`dmptamp run … | head -c 1`: the summary meets a closed pipe, and the failed run is still exit 1."""
    argv = [sys.executable, "-m", "dmptamp.cli", "run", "--runs", "1", "--faults", "1", "--fault-kinds", "remove",
            "--policy", str(policy_path)]
    read, write = os.pipe()
    os.close(read)   # the reader has gone before the first line
    done = subprocess.run(argv, stdout=write, stderr=subprocess.PIPE, text=True, timeout=300)
    os.close(write)
    assert done.returncode == 1 and "Traceback" not in done.stderr and "Exception ignored" not in done.stderr


@pytest.mark.parametrize("make_argv", [
    lambda d: ["run", "--task", str(d / "t.toml"), "--json", str(d / "t.toml")],
    lambda d: ["plan", "--task", str(d / "t.toml"), "--json", str(d / "t.toml")],
    lambda d: ["train", "--out", str(d / "p.npz"), "--json", str(d / "p.npz")],
    lambda d: ["run", "--task", str(d / "t.toml"), "--json", str(d / "r.json"), "--video", str(d / "r.json")],
])
def test_no_output_overwrites_an_input_or_another_output(tmp_path, make_argv):
    (tmp_path / "t.toml").write_bytes(SWAP.read_bytes())
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    code, _, err = cli(*make_argv(tmp_path))
    assert code == 2 and err.count("\n") == 1 and "would be overwritten" in err
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_resume_refuses_an_edited_task_file_or_another_policy(policy_path, tmp_path, reduced_policy):
    """The journal's first line holds the task's content and the policy's hash: `--resume` after editing the task
    file, or with another policy, once mixed both into one JSON; now it is one line and exit 2."""
    task, out = tmp_path / "t.toml", tmp_path / "run.json"
    task.write_bytes(SWAP.read_bytes())
    code, _, err = cli("run", "--task", str(task), "--policy", str(policy_path), "--json", str(out))
    assert code == 0, err
    first = json.loads(out.read_text())
    assert len(first["policy_sha256"]) == 64 and first["policy_sha256"] == reduced_policy.fingerprint
    task.write_text(SWAP.read_text().replace('cell16 = "cube3"', 'cell15 = "cube3"'))
    code, _, err = cli("run", "--task", str(task), "--policy", str(policy_path), "--json", str(out), "--resume")
    assert code == 2 and "another task" in err.splitlines()[-1] and "Traceback" not in err
    task.write_bytes(SWAP.read_bytes())
    other = tmp_path / "other.npz"
    net = dataclasses.replace(reduced_policy.net, b2=reduced_policy.net.b2 + 1e-9)   # the same policy, nearly
    dataclasses.replace(reduced_policy, net=net).save(other)
    code, _, err = cli("run", "--task", str(task), "--policy", str(other), "--json", str(out), "--resume")
    assert code == 2 and "another policy" in err
    assert json.loads(out.read_text()) == first                 # refused: nothing changed


def test_options_that_change_nothing_are_warned_about():
    from dmptamp.cli import build_parser
    from dmptamp.cli.run import idle_options

    def idle(*argv: str) -> list[str]:
        return idle_options(build_parser().parse_args(["run", *argv]))

    assert idle() == [] and idle("--dynamic", "intruder", "--reactive", "off") == []
    assert idle("--reactive", "off") == ["--reactive does nothing without --dynamic"]
    assert idle("--fault-kinds", "slip") == ["--fault-kinds does nothing without --faults RATE"]
    assert idle("--faults", "0.1", "--fault-kinds", "slip") == []
    assert "--detour does nothing with --reactive off" in idle("--dynamic", "intruder", "--reactive", "off",
                                                                "--detour", "on")[0]


def test_the_help_names_every_fault_kind_and_scenario():
    from dmptamp.cli import build_parser
    from dmptamp.sim.dynamic import DYNAMIC_KINDS
    from dmptamp.sim.faults import FAULT_KINDS

    text = " ".join(build_parser()._subparsers._group_actions[0].choices["run"].format_help().split())
    assert all(kind in text for kind in (*FAULT_KINDS, *DYNAMIC_KINDS))
    assert "among slip, nudge, move, remove, turn" in text
