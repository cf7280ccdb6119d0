"""Hostile input as one table: every input class, every case refused as documented, nothing changed.

Each row is one bad input to one entry point — a file, an option, a journal, a sweep, a policy, a
Gymnasium environment, a call of the Python API — and the exit code the README documents for it
(docs/usage.md, "Exit codes"). Every row runs in a fresh copy of one workspace that holds what a user
has: a trained policy, a run's JSON with its journal, a sweep's folder with its report, a task file and
a sweep file. A row passes when

- the command exits with its documented code (a library call raises a `DmptampError` carrying it),
- the error is one line (``dmptamp…: error: …`` on stderr for the command line), with no traceback,
- and no file of the workspace changed: the same names, the same bytes (refused inputs write nothing).

`test_hostile_input.py` draws random inputs with hypothesis; this table names the classes of fault one
by one, so a new entry point or input gets its row here.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from dmptamp.errors import DmptampError
from test_hostile_input import cli

ERROR = "error: "
ROOT = Path(__file__).resolve().parents[1]
SWAP = (ROOT / "examples" / "swap.toml").read_text()
SWEEP = "[sweep]\nruns = 1\nseed = 0\n[base]\nrows = 2\ncols = 2\ncubes = 2\n[vary]\nfaults = [0.0]\n"
SMALL = ["--rows", "2", "--cols", "2", "--cubes", "2"]
TOWER = (ROOT / "examples" / "tower.toml").read_text()
BLOCKS = ("(define (problem x) (:domain blocks) (:objects a b) (:init (ontable a) (on b c) (handempty)) "
          "(:goal (on a b)))")


def snapshot(folder: Path) -> dict[str, str]:
    """Every entry under `folder`: its kind and, for a file, the hash of its bytes."""
    seen = {}
    for path in sorted(folder.rglob("*")):
        name = str(path.relative_to(folder))
        if path.is_symlink():
            seen[name] = "link:" + os.readlink(path)
        elif path.is_file():
            seen[name] = hashlib.sha256(path.read_bytes()).hexdigest()
        else:
            seen[name] = "dir" if path.is_dir() else "other"
    return seen


@pytest.fixture(scope="module")
def original(tmp_path_factory, reduced_policy) -> Path:
    """What a user has: a policy, a run's JSON and journal, a sweep folder with its report, inputs."""
    ws = tmp_path_factory.mktemp("workspace")
    reduced_policy.save(ws / "policy.npz")
    (ws / "task.toml").write_text(SWAP)
    (ws / "sweep.toml").write_text(SWEEP)
    for argv in (["run", "--runs", "1", *SMALL, "--policy", "policy.npz", "--json", "results.json"],
                 ["sweep", "sweep.toml", "--policy", "policy.npz", "--out", "sweep"],
                 ["report", "sweep"]):
        code, _, err = _in(ws, lambda argv=argv: cli(*argv))
        assert code == 0, (argv, err)
    assert (ws / "results.json.jsonl").is_file() and (ws / "sweep" / "report.html").is_file()
    return ws


def _in(folder: Path, call: Callable[[], object]) -> object:
    before = Path.cwd()
    os.chdir(folder)
    try:
        return call()
    finally:
        os.chdir(before)


# -- the rows: each prepares its bad input in the workspace, then returns the call ----------------------

def _file(name: str, content: str | bytes) -> Callable[[Path], None]:
    def make(ws: Path) -> None:
        path = ws / name
        path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return make


def _journal(edit: Callable[[list[str]], list[str]]) -> Callable[[Path], None]:
    """The run's journal with its lines edited (then `--resume` must refuse it and keep it)."""
    def make(ws: Path) -> None:
        path = ws / "results.json.jsonl"
        path.write_text("".join(line + "\n" for line in edit(path.read_text().splitlines())))
    return make


def _header(**changes: object) -> Callable[[list[str]], list[str]]:
    def edit(lines: list[str]) -> list[str]:
        head = json.loads(lines[0])
        head.update(changes)
        return [json.dumps(head), *lines[1:]]
    return edit


def _run_index(index: int) -> Callable[[list[str]], list[str]]:
    def edit(lines: list[str]) -> list[str]:
        entry = json.loads(lines[1])
        entry["index"] = index
        return [lines[0], json.dumps(entry)]
    return edit


def _nothing(ws: Path) -> None:
    return None


def _fifo(name: str) -> Callable[[Path], None]:
    return lambda ws: os.mkfifo(ws / name)


def _link(name: str, target: str) -> Callable[[Path], None]:
    def make(ws: Path) -> None:
        (ws / name).unlink(missing_ok=True)
        (ws / name).symlink_to(target)
    return make


def _replace_by_folder(name: str) -> Callable[[Path], None]:
    def make(ws: Path) -> None:
        (ws / name).unlink()
        (ws / name).mkdir()
    return make


def _both(*steps: Callable[[Path], None]) -> Callable[[Path], None]:
    def make(ws: Path) -> None:
        for step in steps:
            step(ws)
    return make


@dataclass(frozen=True)
class Row:
    """One bad input: its class, how to make it, the command line (or a library call), the documented code,
    and words the message must hold."""

    kind: str
    name: str
    argv: tuple[str, ...] | Callable[[], object]
    code: int
    words: str
    make: Callable[[Path], None] = _nothing

    def __str__(self) -> str:
        return f"{self.kind}: {self.name}"


RUN = ("run", "--runs", "1", *SMALL, "--policy", "policy.npz", "--json", "results.json")
RESUME = (*RUN, "--resume")


def _gym(env_id: str, **kwargs: object) -> Callable[[], object]:
    def call() -> object:
        import gymnasium

        import dmptamp  # noqa: F401  (registers the environments)
        env = gymnasium.make(env_id, **kwargs)
        try:
            return env.reset(seed=0)
        finally:
            env.close()
    return call


def _api(name: str, **kwargs: object) -> Callable[[], object]:
    """`dmptamp.api.NAME(task.toml's task[, the policy], **kwargs)`; `load_policy(**kwargs)` alone."""
    def call() -> object:
        from dmptamp import api
        from dmptamp.task.files import read_task

        if name == "load_policy":
            return api.load_policy(**kwargs)
        task = read_task("task.toml")
        if name == "simulate":
            return api.simulate(task, api.load_policy("policy.npz"), **kwargs)
        return getattr(api, name)(task, **kwargs)
    return call


def _stack_task() -> Callable[[], object]:
    def call() -> object:
        from dmptamp.world.stacks import BlockSize, On, Scene, StackTask, row_places
        return StackTask(Scene(row_places(2), {"a": BlockSize()}), {"p1": ("a",)}, (On("a", "a"),))
    return call


def _task(**kwargs: object) -> Callable[[], object]:
    def call() -> object:
        from dmptamp.world.task import Task
        return Task.on_grid(**kwargs)
    return call


def _retrained(ws: Path) -> None:
    """Another policy: the workspace's with a note added to its settings, so its hash differs."""
    from dmptamp.motion.policy import Policy

    policy = Policy.load(ws / "policy.npz")
    dataclasses.replace(policy, settings={**policy.settings, "note": "another policy"}).save(ws / "other.npz")


ROWS = [
    # files: what the commands read
    Row("file", "a task file that is a FIFO", ("plan", "--task", "fifo.toml"), 2, "not a regular file",
        _fifo("fifo.toml")),
    Row("file", "a device as the task", ("run", "--task", "/dev/zero", "--policy", "policy.npz",
                                         "--json", "results.json"), 2, "not a regular file"),
    Row("file", "a task file that is not TOML", ("run", "--task", "bad.toml", "--json", "results.json",
                                                 "--policy", "policy.npz"), 2, "bad.toml",
        _file("bad.toml", "[grid\nrows = 2\n")),
    Row("file", "a task whose cube stands twice", ("plan", "--task", "twice.toml"), 2, "cube1",
        _file("twice.toml", SWAP.replace('cell14 = "cube3"', 'cell14 = "cube1"'))),
    Row("file", "a task file of binary garbage", ("plan", "--task", "garbage.toml"), 2, "garbage.toml",
        _file("garbage.toml", b"\x00\xff\xfe" * 100)),
    Row("file", "a PDDL domain that is not PDDL", ("plan", "domain.pddl", "problem.pddl", "--json", "results.json"),
        2, "domain.pddl", _both(_file("domain.pddl", "(define (domain"), _file("problem.pddl", "(define"))),
    Row("file", "a missing config", ("train", "--config", "none.toml", "--out", "policy.npz"), 2, "none.toml"),
    Row("file", "a config with a negative r_c*", ("train", "--config", "cfg.toml", "--out", "policy.npz",
                                                  "--json", "results.json"), 2, "rc_star",
        _file("cfg.toml", "[shaping]\nrc_star = -1\n")),
    Row("file", "a config key that does not exist", ("train", "--config", "cfg.toml", "--out", "policy.npz"), 2,
        "nonsense", _file("cfg.toml", "[shaping]\nnonsense = 1\n")),
    Row("file", "a stacking goal in a circle", ("run", "--task", "circle.toml", "--policy", "policy.npz",
                                                "--json", "results.json"), 2, "circle",
        _file("circle.toml", TOWER.replace('on = [["e", "f"]', 'on = [["f", "e"], ["e", "f"]'))),
    Row("file", "a blocks-world block on an unknown block", ("plan", "--task", "bw.pddl", "--json", "results.json"),
        2, "bw.pddl", _file("bw.pddl", BLOCKS)),
    # policies
    Row("policy", "a truncated policy", ("run", "--runs", "1", "--policy", "cut.npz",
                                         "--json", "results.json"), 2, "cut.npz",
        lambda ws: (ws / "cut.npz").write_bytes((ws / "policy.npz").read_bytes()[:300])),
    Row("policy", "a JSON file as the policy", ("run", "--runs", "1", "--policy", "results.json",
                                                "--json", "other.json"), 2, "results.json"),
    Row("policy", "a missing policy", ("trajectory", "--rc", "0.5", "--rl", "1", "--policy", "none.npz",
                                       "--json", "results.json"), 2, "none.npz"),
    Row("policy", "a policy as a folder", ("run", "--runs", "1", "--policy", "sweep", "--json", "results.json"),
        2, "sweep"),
    # options
    Row("option", "no runs", ("run", "--runs", "0", "--policy", "policy.npz", "--json", "results.json"), 2, "runs"),
    Row("option", "a NaN pitch", (*RUN, "--pitch", "nan", "nan"), 2, "pitch"),
    Row("option", "a fault rate above 1", (*RUN, "--faults", "1.5"), 2, "faults"),
    Row("option", "an unknown fault kind", (*RUN, "--faults", "0.1", "--fault-kinds", "explode"), 2, "explode"),
    Row("option", "a grid of 121 cells", ("run", "--rows", "11", "--cols", "11", "--cubes", "2",
                                          "--policy", "policy.npz", "--json", "results.json"), 2, "100"),
    Row("option", "more cubes than cells", ("run", "--rows", "2", "--cols", "2", "--cubes", "5",
                                            "--policy", "policy.npz", "--json", "results.json"), 2, "cubes"),
    Row("option", "an unknown robot", (*RUN, "--robot", "r2d2"), 2, "r2d2"),
    Row("option", "an unknown planner", ("plan", "--task", "task.toml", "--planner", "oracle"), 2, "oracle"),
    Row("option", "a negative time limit", ("plan", "--task", "task.toml", "--time-limit", "-1",
                                            "--json", "results.json"), 2, "time"),
    Row("option", "r_c outside the trained range", ("trajectory", "--rc", "7", "--rl", "1", "--policy", "policy.npz",
                                                    "--json", "results.json"), 2, "r_c"),
    Row("option", "the JSON written over the policy", ("run", "--runs", "1", *SMALL, "--policy", "policy.npz",
                                                        "--json", "policy.npz"), 2, "policy.npz"),
    Row("option", "the JSON written over the task", ("run", "--task", "task.toml", "--policy", "policy.npz",
                                                      "--json", "task.toml"), 2, "task.toml"),
    Row("option", "the video written over the JSON", (*RUN, "--video", "results.json"), 2, "results.json"),
    Row("option", "the policy trained over its JSON", ("train", "--out", "results.json", "--json", "results.json"),
        2, "results.json"),
    Row("option", "resume with figures", (*RESUME, "--figures", "figs"), 2, "--figures"),
    Row("option", "workers and ray together", (*RUN, "--workers", "2", "--ray"), 2, "--ray"),
    Row("option", "no workers", (*RUN, "--workers", "0"), 2, "workers"),
    Row("option", "--places on the grid", (*RUN, "--places", "3"), 2, "only with --scene stacks"),
    Row("option", "99 blocks of random towers", ("run", "--scene", "stacks", "--blocks", "99", "--policy", "policy.npz",
                                                 "--json", "results.json"), 2, "30 blocks"),
    Row("option", "a grid-only option for towers", ("run", "--scene", "stacks", "--pitch", "0.1", "0.1",
                                                    "--policy", "policy.npz", "--json", "results.json"), 2,
        "not for towers"),
    # journals
    Row("journal", "resumed with another seed", (*RESUME, "--seed", "5"), 2, "journal", _nothing),
    Row("journal", "resumed with another policy", ("run", "--runs", "1", *SMALL, "--policy", "other.npz",
                                                   "--json", "results.json", "--resume"), 2, "policy",
        _retrained),
    Row("journal", "a run index outside the experiment", RESUME, 2, "index", _journal(_run_index(7))),
    Row("journal", "a header of another version", RESUME, 2, "another version",
        _journal(_header(format="dmptamp-journal/1"))),
    Row("journal", "binary garbage", RESUME, 2, "journal", _file("results.json.jsonl", b"\x00\xff" * 64 + b"\n")),
    Row("journal", "a folder", RESUME, 2, "results.json.jsonl", _replace_by_folder("results.json.jsonl")),
    Row("journal", "a link to another file", RESUME, 2, "results.json.jsonl", _link("results.json.jsonl", "task.toml")),
    Row("journal", "an edited task file", ("run", "--task", "task.toml", "--policy", "policy.npz",
                                           "--json", "results.json", "--resume"), 2, "journal"),
    # sweeps
    Row("sweep", "vary_sizes as a string", ("sweep", "bad.toml", "--policy", "policy.npz", "--out", "sweep"), 2,
        "vary_sizes", _file("bad.toml", SWEEP.replace("[vary]", 'vary_sizes = "false"\n[vary]'))),
    Row("sweep", "a fractional row count", ("sweep", "bad.toml", "--policy", "policy.npz", "--out", "sweep"), 2,
        "rows", _file("bad.toml", SWEEP.replace("rows = 2", "rows = 2.5"))),
    Row("sweep", "10,100 cells", ("sweep", "bad.toml", "--policy", "policy.npz", "--out", "sweep"), 2,
        "10,000", _file("bad.toml", SWEEP.replace("faults = [0.0]",
                                                   "faults = [" + ", ".join(["0.0"] * 101) + "]\n"
                                                   "dynamic_rate = [" + ", ".join(["0.5"] * 100) + "]"))),
    Row("sweep", "an unknown option", ("sweep", "bad.toml", "--policy", "policy.npz", "--out", "sweep"), 2,
        "colour", _file("bad.toml", SWEEP.replace("[vary]", 'colour = "red"\n[vary]'))),
    Row("sweep", "an empty list to vary", ("sweep", "bad.toml", "--policy", "policy.npz", "--out", "sweep"), 2,
        "faults", _file("bad.toml", SWEEP.replace("faults = [0.0]", "faults = []"))),
    Row("sweep", "a spec that is not TOML", ("sweep", "bad.toml", "--policy", "policy.npz", "--out", "sweep"), 2,
        "bad.toml", _file("bad.toml", "[sweep\n")),
    Row("sweep", "the spec as its own output folder", ("sweep", "sweep.toml", "--policy", "policy.npz",
                                                        "--out", "sweep.toml"), 2, "sweep.toml"),
    # the report
    Row("report", "a folder without run.json", ("report", "empty"), 2, "run.json", lambda ws: (ws / "empty").mkdir()),
    Row("report", "a run.json that is not JSON", ("report", "broken"), 2, "run.json",
        lambda ws: ((ws / "broken").mkdir(), (ws / "broken" / "run.json").write_text("{"))),
    Row("report", "a missing folder", ("report", "nowhere"), 2, "nowhere"),
    # Gymnasium
    Row("gymnasium", "Rearrange-v0 on 20×20", _gym("dmptamp/Rearrange-v0", rows=20, cols=20), 2, "100"),
    Row("gymnasium", "Rearrange-v0 with an unknown planner", _gym("dmptamp/Rearrange-v0", planner="oracle",
                                                                  policy="policy.npz"), 2, "oracle"),
    Row("gymnasium", "Rearrange-v0 with a missing policy", _gym("dmptamp/Rearrange-v0", policy="none.npz"), 2,
        "none.npz"),
    Row("gymnasium", "Rearrange-v0 with an unknown render mode", _gym("dmptamp/Rearrange-v0", render_mode="vr",
                                                                      policy="policy.npz"), 2, "render_mode"),
    Row("gymnasium", "Shape-v0 with an unknown action", _gym("dmptamp/Shape-v0", action="dance",
                                                             policy="policy.npz"), 2, "dance"),
    Row("gymnasium", "Stack-v0 with pyperplan", _gym("dmptamp/Stack-v0", planner="pyperplan", policy="policy.npz"), 2,
        "fd or fd-lama"),
    # the Python API
    Row("api", "a missing policy", _api("load_policy", path="none.npz"), 2, "none.npz"),
    Row("api", "a grid with an infinite pitch", _task(rows=2, cols=2, initial={"cell11": "cube1"},
                                                      goal={"cell12": "cube1"}, pitch=(float("inf"),) * 2),
        2, "cell spacing"),
    Row("api", "a goal cell that does not exist", _task(rows=2, cols=2, initial={"cell11": "cube1"},
                                                        goal={"cell99": "cube1"}), 2, "cell99"),
    Row("api", "an unknown planner", _api("plan", planner="oracle"), 2, "oracle"),
    Row("api", "a stacking goal that puts a block on itself", _stack_task(), 2, "on itself"),
    Row("api", "an unknown robot", _api("simulate", robot="r2d2"), 2, "r2d2"),
    Row("api", "feedback given as a number", _api("simulate", feedback=1), 2, "feedback is True, False or None"),
    Row("api", "feedback given as a word", _api("simulate", feedback="off"), 2, "'off'"),
    Row("api", "a negative seed", _api("simulate", seed=-1), 2, "seed must be a whole number ≥ 0"),
]


@pytest.mark.filterwarnings("ignore:.*render_mode:UserWarning")   # Gymnasium's own, before ours
@pytest.mark.parametrize("row", ROWS, ids=str)
def test_a_bad_input_is_refused_as_documented_and_changes_nothing(original, tmp_path, row):
    ws = tmp_path / "ws"
    shutil.copytree(original, ws, symlinks=True)
    row.make(ws)
    before = snapshot(ws)
    if callable(row.argv):
        with pytest.raises(DmptampError) as caught:
            _in(ws, row.argv)
        code, message = caught.value.exit_code, str(caught.value)
        assert "\n" not in message.strip(), message
    else:
        code, _, err = _in(ws, lambda: cli(*row.argv))
        lines = err.strip().splitlines()
        assert "Traceback" not in err, err
        assert lines and ERROR in lines[-1] and not any(ERROR in line for line in lines[:-1]), err
        message = lines[-1]
    assert code == row.code, message
    assert row.words in message, message
    assert snapshot(ws) == before, "a refused input changed the workspace"


def test_every_input_class_has_rows():
    kinds = {row.kind for row in ROWS}
    assert kinds == {"file", "policy", "option", "journal", "sweep", "report", "gymnasium", "api"}
