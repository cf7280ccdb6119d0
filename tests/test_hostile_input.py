"""Hostile input, property-based: random and malformed files and numbers never crash a command.

Every command is run in-process (`dmptamp.cli.main`) on what hypothesis draws: PDDL mutated from
the real domain and problem, TOML configurations, out-of-range numbers, corrupt and truncated
policy files, unwritable output paths.  The command must exit with a documented code (README: 0, 1,
2, 3); on an error, stderr is one line ``dmptamp…: error: …`` and never a traceback, and an output
file that existed before is left byte for byte as it was.  Scenes are built from the grid options
and `world.grid` (there is no scene file): they are fuzzed through `run`'s options and the model.

Examples are bounded and derandomized, so the suite is fast and the same on every CI run.
"""

from __future__ import annotations

import io
import json
import math
import os
import re
import string
import subprocess
import sys
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dmptamp.cli import main
from dmptamp.config import Config, ConfigError, DMPConfig, load
from dmptamp.errors import DmptampError, InputError, PolicyError
from dmptamp.io import atomic_write
from dmptamp.motion.network import MLP, Scaling
from dmptamp.motion.policy import Policy
from dmptamp.task import domain_text, grid_problem, read_domain, read_problem
from dmptamp.world.grid import CubeSize, GridSpec, Layout, check_state

HOSTILE = settings(max_examples=200, deadline=None, derandomize=True, database=None,
                   suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
EXIT_CODES = {0, 1, 2, 3}
ERROR_LINE = re.compile(r"dmptamp( [a-z]+)?: error: \S")


def cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        try:
            code = main(list(argv))
        except SystemExit as exc:   # argparse's own errors
            code = exc.code if isinstance(exc.code, int) else 2
    return code, out.getvalue(), err.getvalue()


def assert_clean_exit(code: int, err: str) -> None:
    """A documented exit code; an error is one line on stderr, never a traceback."""
    assert code in EXIT_CODES, (code, err)
    assert "Traceback" not in err
    if code != 0:
        lines = err.splitlines()
        assert lines and ERROR_LINE.match(lines[-1]) and not any(ERROR_LINE.match(x) for x in lines[:-1]), err


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("hostile")


@pytest.fixture(scope="module")
def policy_file(work) -> Path:
    """A structurally valid policy (untrained weights): a real file to corrupt."""
    rng = np.random.default_rng(0)
    cfg = Config()
    n = cfg.dmp.n_basis
    policy = Policy(net=MLP.initial(2, 5, 2 * n, rng), x_scale=Scaling(np.zeros(2), np.ones(2)),
                    y_scale=Scaling(-np.ones(2 * n), np.ones(2 * n)), dims=(0, 2), n_basis=n, rc_range=(0.0, 1.0),
                    r_L_values=(0.1, 0.5, 1.0), settings=cfg.to_dict())
    return policy.save(work / "policy.npz")


@pytest.fixture(scope="module")
def unwritable(work) -> list[Path]:
    """Output paths that cannot be written even by root: under a regular file, a directory itself."""
    blocker = work / "a-file"
    blocker.write_text("not a folder\n")
    folder = work / "a-folder"
    folder.mkdir(exist_ok=True)
    return [blocker / "out.json", folder]


# -- PDDL ------------------------------------------------------------------------------------------

PROBLEM = grid_problem(GridSpec(2, 2), {"cell11": "cube1", "cell12": "cube2", "cell13": None, "cell14": None},
                       {"cell11": None, "cell12": None, "cell13": "cube2", "cell14": "cube1"}, "small").text
PDDL_NOISE = st.text(alphabet="()?-:; \n\tabcdefghijklmnopqrstuvwxyz0123456789\u00e9\x00", max_size=12)


@st.composite
def mutated(draw, text: str) -> str:
    """`text` with one to three edits: a cut, a deleted span, inserted noise, a duplicated span, or a
    name swapped for another name of the text (which keeps the syntax and changes the meaning)."""
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(text)))
        j = draw(st.integers(i, min(len(text), i + 40)))
        words = re.findall(r"[^\s()]+", text)
        edit = draw(st.sampled_from(["truncate", "delete", "insert", "duplicate"] + ["swap"] * 2 * bool(words)))
        if edit == "swap":
            old, new = draw(st.sampled_from(words)), draw(st.sampled_from(words))
            occurrences = draw(st.integers(0, 2))   # 0: every one
            text = re.sub(rf"(?<![^\s(]){re.escape(old)}(?![^\s)])", lambda _, new=new: new, text, count=occurrences)
        else:
            text = {"truncate": text[:i], "delete": text[:i] + text[j:], "duplicate": text[:j] + text[i:j] + text[j:],
                    "insert": text[:i] + draw(PDDL_NOISE) + text[i:]}[edit]
    return text


def _write(path: Path, content: str | bytes) -> str:
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return str(path)


@HOSTILE
@given(domain=st.one_of(st.just(domain_text()), mutated(domain_text()), st.binary(max_size=64)),
       problem=st.one_of(mutated(PROBLEM), st.just(PROBLEM), st.binary(max_size=64)))
def test_plan_survives_malformed_pddl(work, domain, problem):
    code, out, err = cli("plan", _write(work / "domain.pddl", domain), _write(work / "problem.pddl", problem),
                         "--time-limit", "10")
    assert_clean_exit(code, err)
    assert code in (0, 2, 3)
    if code == 0:
        assert out.splitlines()[-1].startswith("; ")


@HOSTILE
@given(problem=mutated(PROBLEM))
def test_the_readers_raise_only_input_errors(work, problem):
    domain = read_domain(_write(work / "domain.pddl", domain_text()))
    try:
        read_problem(_write(work / "problem.pddl", problem), domain)
    except InputError as exc:
        assert "\n" not in str(exc) and str(work / "problem.pddl") in str(exc)


# -- configuration files ----------------------------------------------------------------------------

TOML_KEYS = st.sampled_from(["dmp", "pi2", "shaping", "policy", "grounding", "robot", "n_steps", "duration",
                             "rc_star", "clearance", "repeats", "noise", "hidden", "margin", "x"])
TOML_VALUES = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
                        st.text(alphabet=string.ascii_letters, max_size=5))


def _toml_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    return str(v)


TOML_DOCS = st.dictionaries(TOML_KEYS, st.dictionaries(TOML_KEYS, TOML_VALUES, max_size=3), max_size=3).map(
    lambda doc: "".join(f"[{s}]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in kv.items())
                        for s, kv in doc.items()))


@HOSTILE
@given(text=st.one_of(TOML_DOCS, st.text(max_size=40), mutated("[shaping]\nrc_star = 1.3\n[pi2]\nn_samples = 10\n")))
def test_any_config_file_loads_or_is_refused_in_one_line(work, text):
    path = _write(work / "config.toml", text)
    try:
        cfg = load(path)
    except ConfigError as exc:
        assert "\n" not in str(exc)
    else:
        assert all(math.isfinite(v) for section in cfg.to_dict().values() for v in section.values())


@HOSTILE
@given(text=st.one_of(TOML_DOCS, st.binary(max_size=40)))
def test_train_refuses_bad_config_and_output_before_any_work(work, unwritable, text):
    """Every draw fails (a bad file or the unwritable --out), in one line, before training starts."""
    code, _, err = cli("train", "--config", _write(work / "config.toml", text), "--out", str(unwritable[0]))
    assert code == 2
    assert_clean_exit(code, err)


# -- numbers out of range ------------------------------------------------------------------------

NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**9, 10**9),
                    st.sampled_from(["0", "-0", "1e400", "nan", "abc", "", "0x10", "1_000"]))


@HOSTILE
@given(rc=NUMBERS, rl=NUMBERS, start=st.lists(NUMBERS, min_size=3, max_size=3),
       goal=st.one_of(st.none(), st.lists(NUMBERS, min_size=3, max_size=3)))
def test_trajectory_handles_any_numbers(policy_file, rc, rl, start, goal):
    argv = ["trajectory", f"--rc={rc}", f"--rl={rl}", "--policy", str(policy_file), "--json", "-",
            "--start", *map(str, start)]
    argv += ["--goal", *map(str, start if goal is None else goal)]  # None: a zero-length move y0 = g
    code, out, err = cli(*argv)
    assert_clean_exit(code, err)
    if code == 0:
        assert np.isfinite(json.loads(out)["positions"]).all()
    if goal is None:
        assert code == 2


@HOSTILE
@given(options=st.lists(st.tuples(st.sampled_from(["--runs", "--seed", "--rows", "--cols", "--cubes", "--faults"]),
                                  NUMBERS), max_size=4),
       kinds=st.lists(st.sampled_from(["slip", "nudge", "move", "remove", "fire", ""]), max_size=3))
def test_run_validates_its_options_before_simulating(policy_file, unwritable, options, kinds):
    """--json to an unwritable path: every draw ends in one error line before the first simulation."""
    argv = ["run", "--policy", str(policy_file), "--json", str(unwritable[1])]
    argv += [f"{name}={value}" for name, value in options]
    if kinds:
        argv += ["--fault-kinds", *kinds]
    code, _, err = cli(*argv)
    assert code == 2
    assert_clean_exit(code, err)


@HOSTILE
@given(rows=NUMBERS, cols=NUMBERS, cubes=NUMBERS, seed=NUMBERS, limit=NUMBERS)
def test_plan_random_handles_any_numbers(rows, cols, cubes, seed, limit):
    small = [str(v) if not isinstance(v, int) else str(v % 7 - 1) for v in (rows, cols, cubes, seed)]
    code, _, err = cli("plan", "--random", "--rows", small[0], "--cols", small[1], "--cubes", small[2],
                       "--seed", small[3], f"--time-limit={limit}")
    assert_clean_exit(code, err)


@HOSTILE
@given(v_x=NUMBERS, v_y=NUMBERS, L=NUMBERS, H=NUMBERS)
def test_the_world_model_refuses_impossible_geometry(v_x, v_y, L, H):
    """Negative or NaN sizes, and blocks that would overlap their neighbours, are input errors."""
    def number(v):
        try:
            return float(v)
        except ValueError:
            return float("nan")
    try:
        layout = Layout(GridSpec(2, 3, number(v_x), number(v_y)), CubeSize(number(L), number(H)))
    except InputError as exc:
        assert "\n" not in str(exc)
    else:
        xy = np.array(list(layout.cell_xy.values()))
        assert np.isfinite(xy).all() and 0 < layout.cube.L < min(layout.grid.v_x, layout.grid.v_y)
        assert math.isfinite(layout.cube.H) and layout.cube.H > 0


@HOSTILE
@given(state=st.dictionaries(st.sampled_from(["cell11", "cell12", "cell13", "cell14", "cell15", "cell0", "cube1"]),
                             st.sampled_from([None, "cube1", "cube2", "cube3"]), max_size=6))
def test_a_state_names_every_cell_once_and_every_cube_at_most_once(state):
    try:
        check_state(GridSpec(2, 2), state)
    except InputError as exc:
        assert "\n" not in str(exc)
    else:
        cubes = [c for c in state.values() if c]
        assert set(state) == {"cell11", "cell12", "cell13", "cell14"} and len(cubes) == len(set(cubes))


# -- policy files ------------------------------------------------------------------------------------

@st.composite
def corrupted(draw, original: bytes) -> bytes:
    kind = draw(st.sampled_from(["truncate", "flip", "garbage"]))
    if kind == "truncate":
        return original[:draw(st.integers(0, len(original) - 1))]
    if kind == "garbage":
        return draw(st.binary(max_size=200))
    data = bytearray(original)
    for i in draw(st.lists(st.integers(0, len(data) - 1), min_size=1, max_size=8)):
        data[i] ^= draw(st.integers(1, 255))
    return bytes(data)


META_VALUES = st.one_of(st.none(), st.integers(-3, 30), st.floats(allow_nan=True), st.text(max_size=4),
                        st.lists(st.integers(-1, 3), max_size=3),
                        st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


def _with_meta(original: Path, target: Path, key: str, value: object) -> None:
    with np.load(original, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta"]))
    if key.startswith("settings."):
        section, _, name = key.removeprefix("settings.").partition(".")
        if name:
            meta["settings"][section][name] = value
        else:
            meta["settings"][section] = value
    else:
        meta[key] = value
    arrays["meta"] = np.array(json.dumps(meta))
    with open(target, "wb") as fh:
        np.savez(fh, **arrays)


@HOSTILE
@given(data=st.data())
def test_a_corrupt_or_truncated_policy_is_refused_in_one_line(work, policy_file, data):
    broken = work / "broken.npz"
    broken.write_bytes(data.draw(corrupted(policy_file.read_bytes())))
    code, out, err = cli("trajectory", "--rc", "0.5", "--rl", "1", "--policy", str(broken), "--json", "-")
    assert_clean_exit(code, err)
    assert code in (0, 2)
    if code == 0:   # a flipped byte that zip and numpy do not notice (e.g. in a timestamp) changes nothing
        assert np.isfinite(json.loads(out)["positions"]).all()


def _trainable(key: str, value: object) -> bool:
    """The oracle: does the policy file, with `value` under `key`, still describe a policy that `train`
    could have written under the settings it records (the fixture's: the thesis' B = 20, N = 10, r_c* = 1,
    r_L ∈ {0.1, 0.5, 1.0}, θ over X and Z)?  Written from the README and eq. 3.3, not from the loader."""
    def integer(v: object) -> bool:
        return isinstance(v, int) and not isinstance(v, bool)

    def number(v: object) -> bool:
        return (isinstance(v, (int, float)) and not isinstance(v, bool)) and math.isfinite(v)

    if key == "dims":
        return isinstance(value, list) and all(integer(v) for v in value) and value == [0, 2]
    if key == "n_basis":
        return integer(value) and value == 10
    if key == "rc_range":   # [r_c,min, r_c*], 0 ≤ r_c,min < r_c* (r_c,min > 0: a recorded demonstration's own)
        return (isinstance(value, list) and len(value) == 2 and all(number(v) for v in value)
                and 0 <= value[0] < 1 and value[1] == 1)
    if key == "r_L_values":  # steepness values of the library's pairs (b, B + 1 − b), eq. 3.3, increasing
        library = [(20 + 2 - 2 * b) / 20 for b in range(1, 11)]
        return (isinstance(value, list) and len(value) > 0 and all(number(v) for v in value)
                and all(min(abs(v - r) for r in library) < 1e-9 for v in value)
                and all(b > a for a, b in zip(value, value[1:], strict=False)))
    if key == "settings.dmp.n_steps":   # at least one time step per basis function (N = 10), at most config's
        return integer(value) and 10 <= value <= DMPConfig.maximum["n_steps"]
    if key == "settings.dmp.duration":
        return number(value) and 0 < value <= DMPConfig.maximum["duration"]
    if key == "settings.shaping.n_borders":   # 0.1, 0.5 and 1.0 must be steepness values of B borders
        return integer(value) and 2 <= value <= 1000 and all(
            any(abs((value + 2 - 2 * b) / value - r) < 1e-9 for b in range(1, value // 2 + 1)) for r in (0.1, 0.5, 1.0))
    return False   # format, or a whole settings section replaced: never a policy of ours


@HOSTILE
@given(key=st.sampled_from(["format", "dims", "n_basis", "rc_range", "r_L_values", "settings", "settings.dmp",
                            "settings.dmp.n_steps", "settings.dmp.duration", "settings.shaping.n_borders"]),
       value=META_VALUES)
def test_a_policy_with_nonsense_settings_is_refused_in_one_line(work, policy_file, key, value):
    """Exit 0 only for what training could have written; everything else is a one-line exit 2."""
    broken = work / "meta.npz"
    _with_meta(policy_file, broken, key, value)
    code, out, err = cli("trajectory", "--rc", "0.5", "--rl", "1", "--policy", str(broken), "--json", "-")
    assert_clean_exit(code, err)
    trainable = _trainable(key, value)
    assert code == (0 if trainable else 2), (key, value, err)
    try:
        Policy.load(broken)
    except PolicyError as exc:
        assert not trainable and "\n" not in str(exc)
    else:
        assert trainable


def test_the_oracle_knows_the_settings_of_the_fixture(work, policy_file):
    """The unmodified values are trainable, and so are the few others the README allows."""
    with np.load(policy_file, allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
    for key in ("dims", "n_basis", "rc_range", "r_L_values"):
        assert _trainable(key, meta[key]), key
    assert _trainable("settings.dmp.n_steps", meta["settings"]["dmp"]["n_steps"])
    assert _trainable("settings.dmp.n_steps", 10)
    assert not _trainable("settings.dmp.n_steps", 9) and not _trainable("settings.shaping.n_borders", 10)
    assert _trainable("settings.shaping.n_borders", 20) and _trainable("settings.dmp.duration", 3)


# -- output paths and atomic writes ------------------------------------------------------------------

def test_unwritable_outputs_fail_early_in_one_line(work, policy_file, unwritable):
    """Refused before any work (the interrupted writes over existing files are the tests further down)."""
    for bad in unwritable:
        for argv in (["train", "--out", str(bad)], ["train", "--json", str(bad), "--out", str(work / "p.npz")],
                     ["run", "--policy", str(policy_file), "--json", str(bad)],
                     ["run", "--policy", str(policy_file), "--video", str(bad)],
                     ["plan", "--random", "--write-pddl", str(unwritable[0])]):
            code, _, err = cli(*argv)
            assert code == 2, argv
            assert_clean_exit(code, err)
            assert "cannot write" in err
    assert not (work / "p.npz").exists()


def test_a_failing_command_leaves_existing_outputs_untouched(work, policy_file):
    outputs = {name: work / name for name in ("keep.json", "keep.npz", "keep.mp4")}
    for path in outputs.values():
        path.write_bytes(b"precious\n")
    bad_config = _write(work / "bad.toml", "[shaping]\nrc_star = -1\n")
    for argv in (["train", "--config", bad_config, "--out", str(outputs["keep.npz"]),
                  "--json", str(outputs["keep.json"])],
                 ["run", "--policy", str(work / "missing.npz"), "--json", str(outputs["keep.json"])],
                 ["run", "--policy", str(policy_file), "--rows", "2", "--cols", "2", "--cubes", "4",
                  "--json", str(outputs["keep.json"]), "--video", str(outputs["keep.mp4"])]):
        code, _, err = cli(*argv)
        assert code == 2 and ERROR_LINE.match(err)
    assert all(path.read_bytes() == b"precious\n" for path in outputs.values())


@pytest.mark.parametrize("interruption, code", [(OSError(28, "No space left on device"), 2),
                                               (KeyboardInterrupt(), 130)])
def test_an_interrupted_train_leaves_the_existing_policy_byte_for_byte(tmp_path, policy_file, monkeypatch,
                                                                        interruption, code):
    """`train --out` over an existing policy, cut off while the new one is half written (disk full, or ^C):
    the old file stays as it was, and no temporary file is left beside it."""
    existing = tmp_path / "policy.npz"
    existing.write_bytes(policy_file.read_bytes())
    before = existing.read_bytes()

    def cut_short(fh, **arrays):
        fh.write(b"PK\x03\x04 the first bytes of a new policy")
        raise interruption

    monkeypatch.setattr(np, "savez", cut_short)
    quick = _write(tmp_path / "quick.toml", "[policy]\nmax_epochs = 2\nsamples = 500\n")
    got, _, err = cli("train", "--repeats", "1", "--config", quick, "--out", str(existing))
    assert got == code, err
    assert existing.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["policy.npz", "quick.toml"]
    if code == 2:
        assert_clean_exit(got, err)
        assert "cannot write" in err and "No space left on device" in err


DEEP_TOML, HUGE_TOML = "rows = " + "[" * 700 + "]" * 700 + "\n", "[grid]\nrows = " + "9" * 5000 + "\n"


@pytest.mark.parametrize("command", [["plan", "--task"], ["train", "--config"], ["sweep"], ["report"]])
@pytest.mark.parametrize("kind", ["deep", "huge"])
def test_text_nested_too_deeply_or_with_a_huge_number_is_one_line(tmp_path, command, kind):
    """tomllib and json raise RecursionError, or ValueError past 4,300 digits: tracebacks before."""
    if command == ["report"]:
        (tmp_path / "run.json").write_text("[" * 100_000 + "]" * 100_000 if kind == "deep" else
                                           '{"a": ' + "9" * 5000 + "}")
        target = tmp_path
    else:
        target = _write(tmp_path / "t.toml", DEEP_TOML if kind == "deep" else HUGE_TOML)
    code, _, err = cli(*command, str(target))
    assert code == 2, err
    assert_clean_exit(code, err)
    assert ("nested too deeply" if kind == "deep" else "more than 4,300 digits") in err


def test_a_train_whose_figures_cannot_be_written_leaves_the_policy_and_its_json(tmp_path, policy_file, monkeypatch):
    """A full disk at the figures (written last before) had replaced the policy and the JSON already: the figures
    are written first now, and their failure is exit 2 with both files as they were."""
    from matplotlib.figure import Figure

    existing, summary = tmp_path / "policy.npz", tmp_path / "train.json"
    existing.write_bytes(policy_file.read_bytes())
    summary.write_text('{"an": "earlier training"}\n')
    before = existing.read_bytes(), summary.read_bytes()

    def full(self, *args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", full)
    quick = _write(tmp_path / "quick.toml", "[policy]\nmax_epochs = 2\nsamples = 500\n")
    got, _, err = cli("train", "--repeats", "1", "--config", quick, "--out", str(existing), "--json", str(summary),
                      "--figures", str(tmp_path / "figs"))
    assert got == 2 and "cannot write" in err and "No space left on device" in err, err
    assert_clean_exit(got, err)
    assert (existing.read_bytes(), summary.read_bytes()) == before


def test_a_journal_on_a_full_disk_is_one_line_and_its_close_does_not_fail(tmp_path):
    """The journal's write fails (disk full): one line that says how many runs it keeps; closing it then (its
    buffer unwritable too) raised a second, uncaught OSError with a traceback."""
    from dmptamp.experiments.engines.journal import Journal

    class Full:
        def write(self, *args):
            raise OSError(28, "No space left on device")

        flush = close = fileno = write

    header = {"experiment": {"seed": 1}, "runs": 2}
    book = Journal.open(tmp_path / "j.jsonl", header, resume=False)
    book._file.close()
    book._file = Full()
    with pytest.raises(DmptampError, match=r"cannot write the journal .* it keeps 0 run\(s\): free the space"):
        book.append(0, {"seed": 1}, SimpleNamespace(to_json=dict))
    book.close()


def test_an_interrupted_run_leaves_the_existing_results_byte_for_byte(tmp_path, monkeypatch, reduced_policy):
    """`run --json` over an existing result, the disk full halfway through writing the new one."""
    policy = reduced_policy.save(tmp_path / "policy.npz")
    existing = tmp_path / "run.json"
    existing.write_text('{"an": "earlier result"}\n')
    before = existing.read_bytes()
    write_text = Path.write_text

    def half_then_full(self, text, *args, **kwargs):
        write_text(self, text[: len(text) // 2], *args, **kwargs)
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Path, "write_text", half_then_full)
    swap = str(Path(__file__).resolve().parents[1] / "examples" / "swap.toml")
    code, _, err = cli("run", "--task", swap, "--policy", str(policy), "--json", str(existing))
    monkeypatch.undo()
    assert code == 2 and "cannot write" in err
    assert_clean_exit(code, err)
    assert existing.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []      # no temporary file left


@HOSTILE
@given(chunks=st.lists(st.binary(min_size=1, max_size=64), min_size=1, max_size=5), fail_after=st.integers(0, 5))
def test_an_interrupted_atomic_write_keeps_the_old_file(work, chunks, fail_after):
    target = work / "atomic.bin"
    target.write_bytes(b"old contents")

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            for k, chunk in enumerate(chunks):
                if k == fail_after:
                    raise OSError(28, "No space left on device")
                fh.write(chunk)

    if fail_after < len(chunks):
        with pytest.raises(InputError, match="cannot write .*No space left on device"):
            atomic_write(target, write)
        assert target.read_bytes() == b"old contents"
    else:
        atomic_write(target, write)
        assert target.read_bytes() == b"".join(chunks)
    assert [p.name for p in work.glob(".atomic.bin.*")] == []


def test_a_policy_truncated_inside_the_zip_directory_is_refused(work, policy_file):
    """The zip's central directory sits at the end: losing only the last byte is already refused."""
    broken = work / "cut.npz"
    broken.write_bytes(policy_file.read_bytes()[:-1])
    with pytest.raises(PolicyError, match="corrupt"):
        Policy.load(broken)


# -- inputs that hung, ran out of memory or gave tracebacks (issue 25) ---------------------------------

SWAP_TOML = (Path(__file__).resolve().parents[1] / "examples" / "swap.toml").read_text()


def one_line(result: tuple[int, str, str], words: str) -> None:
    code, _, err = result
    last = err.strip().splitlines()[-1] if err.strip() else ""
    assert code == 2 and words in last and "Traceback" not in err, err


def test_a_fifo_or_a_device_as_a_task_is_refused_at_once(tmp_path):
    import os

    fifo = tmp_path / "task.toml"
    os.mkfifo(fifo)                                 # once: plan hung reading it
    one_line(cli("plan", "--task", str(fifo)), "not a regular file")
    one_line(cli("plan", "--task", "/dev/zero"), "not a regular file")   # once: read until memory ran out
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (17 << 20))
    one_line(cli("plan", "--task", str(big)), "more than the")


def test_an_enormous_grid_in_a_task_file_is_refused_before_its_cells_are_made(tmp_path):
    task = tmp_path / "huge.toml"
    task.write_text(SWAP_TOML.replace("rows = 2", "rows = 100000").replace("cols = 3", "cols = 100000"))
    one_line(cli("plan", "--task", str(task)), "the planners handle at most 100")   # once: 72 s, then out of memory


@pytest.mark.parametrize("argv, words", [
    (["run", "--runs", "1", "--pitch", "1e308", "1e308"], "cell spacing"),
    (["trajectory", "--rc", "0.5", "--rl", "1", "--goal", "1e308", "0", "0"], "within ±10 m"),
])
def test_absurd_lengths_on_the_command_line_name_their_cause(argv, words):
    code, _, err = cli(*argv)
    assert code == 2 and words in err and "RuntimeWarning" not in err


def test_physical_ranges_hold_in_the_library_and_in_task_files(tmp_path):
    with pytest.raises(InputError, match="cell spacing"):
        GridSpec(3, 3, v_x=math.inf, v_y=math.inf)                       # once: NaN cell positions
    with pytest.raises(InputError, match="cube sizes must lie in"):
        CubeSize(1e-9, 0.04)                                             # once: a MuJoCo traceback
    tiny = tmp_path / "tiny.toml"
    tiny.write_text(SWAP_TOML.replace("L = 0.04", "L = 1e-9"))
    code, _, err = cli("plan", "--task", str(tiny))
    assert code == 2 and "Traceback" not in err


def test_a_config_that_would_train_forever_is_refused(tmp_path):
    config = tmp_path / "c.toml"
    config.write_text("[shaping]\nrc_star = 1e9\n")
    with pytest.raises(ConfigError, match=r"\[shaping\] rc_star must be at most 5"):
        load(config)


def test_a_policy_whose_array_header_claims_terabytes_is_corrupt_not_out_of_memory(tmp_path, reduced_policy):
    import zipfile

    good = reduced_policy.save(tmp_path / "good.npz")
    bad = tmp_path / "bad.npz"
    with zipfile.ZipFile(good) as source, zipfile.ZipFile(bad, "w") as target:
        for member in source.infolist():
            data = source.read(member)
            if member.filename == "w1.npy":
                header = np.lib.format.header_data_from_array_1_0(np.zeros((1, 1)))
                header["shape"] = (1 << 20, 1 << 20)              # 8 TiB of float64
                buffer = io.BytesIO()
                np.lib.format.write_array_header_1_0(buffer, header)
                data = buffer.getvalue() + data[len(buffer.getvalue()):]
            target.writestr(member, data)
    with pytest.raises(PolicyError, match="corrupt or not a dmptamp policy.*declares"):
        Policy.load(bad)


@pytest.mark.parametrize("redirect", ["> /dev/full", ">&-"])
@pytest.mark.parametrize("json", [[], ["--json", "-"]])
def test_an_unwritable_standard_output_is_one_line_exit_2(redirect, json):
    """A full disk (/dev/full) or a closed stdout: tracebacks (exit 1, 120) before; and the JSON to a full stdout,
    buffered until the interpreter's exit, then went nowhere with exit 0."""
    swap = Path(__file__).resolve().parents[1] / "examples" / "swap.toml"
    command = f"{Path(sys.executable).parent / 'dmptamp'} plan --task {swap} {' '.join(json)} {redirect}"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}   # stdout buffered, as by default
    done = subprocess.run(["bash", "-c", command], stderr=subprocess.PIPE, text=True, timeout=60, env=env)
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    last = done.stderr.splitlines()[-1]
    assert "cannot write to standard output" in last and done.stderr.count("dmptamp: error") == 1


def test_a_json_or_video_output_does_not_replace_a_policy(tmp_path, policy_file):
    """`train --json p.npz`, `run --json p.npz` and `run --video p.npz` replaced the policy there."""
    target = tmp_path / "p.npz"
    target.write_bytes(policy_file.read_bytes())
    swap = str(Path(__file__).resolve().parents[1] / "examples" / "swap.toml")
    tower = str(Path(__file__).resolve().parents[1] / "examples" / "tower.toml")
    for argv in (["train", "--repeats", "1", "--json", str(target), "--out", str(tmp_path / "new.npz")],
                 ["run", "--task", swap, "--policy", str(policy_file), "--json", str(target)],
                 ["run", "--task", swap, "--policy", str(policy_file), "--video", str(target)],
                 ["run", "--task", tower, "--policy", str(policy_file), "--video", str(target)]):   # towers too
        code, _, err = cli(*argv)
        assert code == 2 and "holds something other than" in err, err
        assert_clean_exit(code, err)
        assert target.read_bytes() == policy_file.read_bytes()


@pytest.mark.parametrize("argv", [["train", "--repeats", "1", "--out", "-"], ["run", "--runs", "1", "--video", "-"]])
def test_a_dash_is_stdout_for_json_alone(tmp_path, monkeypatch, argv):
    """`train --out -` and `run --video -` wrote files named '-'."""
    monkeypatch.chdir(tmp_path)
    code, _, err = cli(*argv)
    assert code == 2 and "only --json writes to stdout" in err, err
    assert not (tmp_path / "-").exists()



def test_a_path_with_a_line_break_is_still_a_one_line_error(tmp_path):
    """The error quoted the path as it is: two lines on stderr."""
    code, _, err = cli("plan", "--task", str(tmp_path / "a\nb.toml"))
    assert code == 2 and err.count("\n") == 1 and "a\\nb.toml" in err, err
