"""Learning from a recorded demonstration (`train --demo`): the recordings, the cut, the frame, the fit, the files.

The recordings in tests/data/demos are the scripted operator's of `sim.operator` (`scripts/record_demos.py`
writes them; `test_the_shipped_recordings_are_the_operators` holds them to it)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from dmptamp.cli import main
from dmptamp.config import Config, DMPConfig, ShapingConfig
from dmptamp.errors import InputError
from dmptamp.motion.demonstration import canonical, demonstrate, recorded
from dmptamp.motion.dmp import DMP, Placement, minimum_jerk_profile
from dmptamp.motion.recording import Recording, transfer
from dmptamp.motion.recording_files import read_recordings, write_csv, write_lerobot, write_npz, write_robomimic

DEMOS = Path(__file__).parent / "data" / "demos"
FORMATS = [("clean.csv", 1), ("clean.npz", 1), ("clean.hdf5", 2), ("clean_lerobot", 2)]
HOSTILE = {   # file → what its one-line refusal says
    "short.csv": "holds 2 samples: a recording needs at least 3",
    "nan.csv": "is not a finite number",
    "backwards.csv": "time does not increase at sample",
    "never_closes.csv": "the gripper never closes",
    "brief.csv": "basis functions need at least 20",
}
CFG = DMPConfig()


def synthetic(heading: float = 0.0, rise: float = 0.0, sideways: float = 0.0, lift: float = 0.02,
              length: float = 0.3, rate: float = 100.0, pause: float = 0.0) -> Recording:
    """A 3 s minimum-jerk transfer with rests of 0.5 s around it, turned by `heading` degrees, rising by `rise`
    m, stopping for `pause` s half way."""
    t = np.arange(0.0, 4.0 + pause, 1.0 / rate)
    m = np.interp(t, [0.5, 3.5], [0.0, 1.0])
    m = m**3 * (10 - 15 * m + 6 * m**2)
    if pause:   # the clock of the move stands still for `pause` s in its middle, where m = 0.5
        moving = np.where(t < 2.0, t, np.maximum(2.0, t - pause))
        m = minimum_jerk_profile(3001)[np.round(np.interp(moving, [0.5, 3.5], [0.0, 3000.0])).astype(int)]
    a = math.radians(heading)
    along, side = np.array([math.cos(a), math.sin(a), 0.0]), np.array([-math.sin(a), math.cos(a), 0.0])
    bump = np.sin(np.pi * m)[:, None]
    pos = (np.array([0.4, -0.1, 0.05]) + m[:, None] * (length * along + [0.0, 0.0, rise])
           + bump * (lift * np.array([0.0, 0.0, 1.0]) + sideways * side))
    return Recording(t, pos, None, "synthetic")


def test_a_recording_is_checked_before_it_is_used():
    t, pos = np.linspace(0, 1, 10), np.zeros((10, 3))
    with pytest.raises(InputError, match="must match"):
        Recording(t, pos[:5])
    with pytest.raises(InputError, match="sample 3 is not a finite number"):
        Recording(t, np.where(np.arange(10)[:, None] == 3, np.nan, pos))
    with pytest.raises(InputError, match="time does not increase at sample 5"):
        Recording(np.r_[t[:5], t[4], t[6:]], pos)
    with pytest.raises(InputError, match="metres, not millimetres"):
        Recording(t, pos + 5000.0)
    with pytest.raises(InputError, match="one number per sample"):
        Recording(t, pos, np.ones(9))


def test_the_transfer_is_cut_at_rest_with_a_pause_kept_and_by_the_gripper_alike():
    """Without a gripper signal the move between rests is found (its ends where it starts and stops moving);
    with one, the closed span narrowed to the same move; the reach and withdrawal of the operator are cut."""
    rec = read_recordings(DEMOS / "clean.csv")[0]
    by_gripper = transfer(rec, CFG.n_steps, CFG.n_basis)
    at_rest = transfer(Recording(rec.t, rec.pos, None, "no gripper"), CFG.n_steps, CFG.n_basis)
    assert by_gripper.cut == "gripper" and at_rest.cut == "rest"
    assert abs(by_gripper.duration - at_rest.duration) < 0.05
    assert 3.0 < by_gripper.duration < 3.3   # the operator's 3.0 s move and 0.2 s pause, the slow ends trimmed
    assert np.linalg.norm(by_gripper.positions[-1] - by_gripper.positions[0]) == pytest.approx(0.2, abs=1e-3)
    # the pause stays in: a stretch of the transfer where the hand stands (nearly) still
    speed = np.linalg.norm(np.diff(by_gripper.positions, axis=0), axis=1) / np.diff(by_gripper.times)[0]
    middle = speed[len(speed) // 4: 3 * len(speed) // 4]
    assert middle.min() < 0.02 * speed.max()


@pytest.mark.parametrize("pause, kept", [(0.4, True), (0.8, False)])
def test_without_a_gripper_signal_a_pause_shorter_than_half_a_second_stays_in_the_transfer(pause, kept):
    """Rests of 0.5 s or longer split a recording into movements; the transfer is the one that goes farthest."""
    tr = transfer(synthetic(pause=pause), CFG.n_steps, CFG.n_basis)
    if kept:
        assert tr.duration > 3.0 + pause - 0.3
        assert np.linalg.norm(tr.positions[-1] - tr.positions[0]) == pytest.approx(0.3, abs=2e-3)
    else:   # two movements of 0.15 m each: one of them
        assert tr.duration < 1.8
        assert np.linalg.norm(tr.positions[-1] - tr.positions[0]) == pytest.approx(0.15, abs=0.01)


def test_the_canonical_frame_undoes_heading_pitch_and_scale_and_reports_what_it_drops():
    rec = synthetic(heading=30.0, rise=0.05, sideways=0.004)
    demo = demonstrate([rec], CFG)
    fit = demo.fits[0]
    assert fit.heading_deg == pytest.approx(30.0, abs=0.1)
    assert fit.pitch_deg == pytest.approx(math.degrees(math.atan2(0.05, 0.3)), abs=0.1)
    assert fit.length_m == pytest.approx(math.hypot(0.3, 0.05), abs=1e-3)
    assert fit.lateral_max_mm == pytest.approx(4.0, abs=0.2)
    assert np.allclose(demo.canonical[0], 0.0) and np.allclose(demo.canonical[-1], [CFG.demo_length, 0, 0])
    assert np.all(demo.canonical[:, 1] == 0.0)
    # the placement of the canonical frame maps it back onto the recording (the sideways part aside)
    tr = demo.transfers[0]
    y, scale, rot = canonical(tr, CFG.demo_length)
    back = Placement.between(tr.positions[0], tr.positions[-1], CFG.demo_length).apply(y)
    assert np.allclose(back, tr.positions, atol=1e-12) and scale == pytest.approx(fit.length_m / CFG.demo_length)


def test_several_recordings_are_combined_by_their_mean_which_is_the_joint_least_squares_fit():
    recs = [synthetic(lift=0.01), synthetic(lift=0.03, heading=90.0, length=0.25)]
    demo = demonstrate(recs, CFG)
    dmp = DMP(CFG)
    planar = []
    for r in recs:
        y, _, _ = canonical(transfer(r, CFG.n_steps, CFG.n_basis), CFG.demo_length)
        y[:, 1] = 0.0
        planar.append(y)
    stacked, *_ = np.linalg.lstsq(np.vstack([dmp.A, dmp.A]), np.vstack([p - dmp.b_demo for p in planar]), rcond=None)
    assert np.allclose(demo.theta, stacked, atol=1e-9)
    assert np.allclose(DMP(CFG, demo.canonical).theta_demo, demo.theta)


@pytest.mark.parametrize("name, episodes", FORMATS)
def test_every_format_gives_a_demonstration_the_dmp_reproduces_within_2_mm(name, episodes):
    demo = recorded([DEMOS / name], CFG)
    assert len(demo.fits) == episodes
    for fit in demo.fits:
        assert fit.cut == "gripper" and fit.samples >= 2 * CFG.n_basis
        assert fit.length_m == pytest.approx(0.2, abs=1e-3) and fit.lateral_max_mm < 0.01
        assert fit.rms_mm <= 2.0 and fit.max_mm < 8.0
    summary = demo.summary()
    assert summary["rms_mm"] == pytest.approx(max(f.rms_mm for f in demo.fits), abs=1e-6)
    assert len(summary["recordings"]) == episodes


def test_tremor_is_filtered_the_demonstration_matches_the_noise_free_one():
    """The operator's tremor (3 × 0.2 mm at 8–11 Hz) changes the learned path's shape (its height over the
    way along) by under half a millimetre, and where the move is cut by under 0.1 s."""
    clean = recorded([DEMOS / "clean.csv"], CFG)
    scale = clean.fits[0].length_m / CFG.demo_length
    x = np.linspace(0.005, 0.145, 100)
    for name in ("tremor.csv", "rest.csv"):
        shaky = recorded([DEMOS / name], CFG)
        gap = np.interp(x, shaky.canonical[:, 0], shaky.canonical[:, 2]) - np.interp(x, clean.canonical[:, 0],
                                                                                     clean.canonical[:, 2])
        assert np.abs(gap).max() * scale * 1000 < 0.5, name
        assert abs(shaky.fits[0].duration_s - clean.fits[0].duration_s) < 0.1
        assert 0.1 < shaky.fits[0].lateral_max_mm < 1.0   # the tremor's sideways part, reported and dropped


def test_sensor_noise_is_filtered_before_the_speed_finds_the_rests():
    """A motion-capture rate (200 Hz) with 0.3 mm of white noise, no gripper signal: the speed that finds the
    rests is differentiated after smoothing, so the transfer is cut where the noise-free one is (within
    0.2 s) and its shape is kept (within 0.5 mm)."""
    rec = synthetic(rate=200.0)
    noisy = Recording(rec.t, rec.pos + np.random.default_rng(0).normal(0.0, 0.0003, rec.pos.shape), None, "noisy")
    clean, shaky = demonstrate([rec], CFG), demonstrate([noisy], CFG)
    assert abs(clean.fits[0].duration_s - shaky.fits[0].duration_s) < 0.2
    assert 2.8 < clean.fits[0].duration_s < 3.0   # the 3 s move, its ends below 1 % of the peak speed trimmed
    x = np.linspace(0.005, 0.145, 100)
    scale = clean.fits[0].length_m / CFG.demo_length
    gap = np.interp(x, shaky.canonical[:, 0], shaky.canonical[:, 2]) - np.interp(x, clean.canonical[:, 0],
                                                                                 clean.canonical[:, 2])
    assert np.abs(gap).max() * scale * 1000 < 0.5


def test_the_writers_and_readers_round_trip(tmp_path):
    base = synthetic()
    t = base.t + np.random.default_rng(0).uniform(0.0, 0.004, len(base.t))   # uneven stamps
    rec = Recording(t, base.pos, (t > 1).astype(float), "x")
    write_csv(tmp_path / "a.csv", rec)
    write_npz(tmp_path / "a.npz", rec)
    write_robomimic(tmp_path / "a.hdf5", [rec, rec], 50.0)
    write_lerobot(tmp_path / "lr", [rec], 50.0)
    for path in ("a.csv", "a.npz", "lr"):
        (back,) = read_recordings(tmp_path / path)
        assert np.allclose(back.t, rec.t) and np.allclose(back.pos, rec.pos, atol=1e-8)
        assert np.array_equal(back.gripper, rec.gripper)
    robomimic = read_recordings(tmp_path / "a.hdf5")
    assert len(robomimic) == 2 and np.allclose(robomimic[1].t, np.arange(len(t)) / 50.0)
    assert np.array_equal(robomimic[0].gripper, rec.gripper)


def test_the_shipped_recordings_are_the_operators(tmp_path):
    """tests/data/demos is what `scripts/record_demos.py` writes from the simulator: the same header, samples,
    times and gripper signal, the positions within 1 µm (MuJoCo's contacts amplify a CPU's last bits to
    ~0.1 µm: the recordings of one machine are not the bytes of another's)."""
    import runpy

    runpy.run_path(str(Path(__file__).parents[1] / "scripts" / "record_demos.py"), run_name="record")["main"](tmp_path)
    for name in ("clean.csv", "tremor.csv", "rest.csv", "brief.csv", "nan.csv", "backwards.csv", "short.csv"):
        ours, shipped = ((folder / name).read_text().splitlines() for folder in (tmp_path, DEMOS))
        assert ours[0] == shipped[0] and len(ours) == len(shipped), name
        rows, expected = (np.array([line.split(",") for line in lines[1:]], dtype=float) for lines in (ours, shipped))
        columns = ours[0].split(",")
        exact = [columns.index(c) for c in ("t", "gripper") if c in columns]
        assert np.array_equal(rows[:, exact], expected[:, exact], equal_nan=True), name
        assert np.allclose(rows, expected, rtol=0.0, atol=1e-6, equal_nan=True), name


def _edited(tmp: Path, name: str, edit) -> str:
    """clean.csv with its rows (t, x, y, z, gripper as floats) changed by `edit`, written as `name`."""
    rows = np.loadtxt(DEMOS / "clean.csv", delimiter=",", skiprows=1)
    rows = edit(rows.copy())
    np.savetxt(tmp / name, rows, delimiter=",", header="t,x,y,z,gripper", comments="", fmt="%.9g")
    return name


def _hostile_recordings(tmp: Path) -> dict[str, str]:
    """Recordings a tracker or a user gets wrong (found by a hostile test): what each refusal says."""
    def two_picks(r):
        later = r.copy()
        later[:, 0] += r[-1, 0] + 0.1
        return np.vstack([r, later])

    def spike(r):
        r[len(r) // 2, 1] = 1.5
        return r

    def scaled(column, factor):
        def edit(r):
            r[:, column] *= factor
            return r
        return edit

    made = {_edited(tmp, "mm.csv", scaled([1, 2, 3], 1000.0)): "not in metres",
            _edited(tmp, "ms.csv", scaled([0], 1000.0)): "are the time stamps in seconds?",
            _edited(tmp, "inverted.csv", lambda r: np.column_stack([r[:, :4], 1 - r[:, 4]])):
                "closed at the recording's first",
            _edited(tmp, "two_picks.csv", two_picks): "the gripper closes 2 times",
            _edited(tmp, "spike.csv", spike): "a tracker's glitch"}
    (tmp / "dupx.csv").write_text("t,x,y,z,x\n0,0,0,0,0\n")
    (tmp / "longrow.csv").write_text("t,x,y,z\n0,0,0,0,7\n")
    (tmp / "underscore.csv").write_text("t,x,y,z\n1_0,0,0,0\n")
    (tmp / "longfield.csv").write_text("t,x,y,z\n" + "1" * 200_000 + ",0,0,0\n")
    xyz = [("x", float), ("y", float), ("z", float)]
    np.savez(tmp / "structured.npz", t=np.arange(5.0), pos=np.zeros(5, dtype=xyz))
    np.savez(tmp / "datetime.npz", t=np.arange(5).astype("datetime64[s]"), pos=np.zeros((5, 3)))
    import h5py

    with h5py.File(tmp / "loop.hdf5", "w") as f:
        f["data/demo_0/obs/robot0_eef_pos"] = h5py.SoftLink("/data/demo_0/obs/robot0_eef_pos")
    with h5py.File(tmp / "nan_action.hdf5", "w") as f:
        f["data/demo_0/obs/robot0_eef_pos"] = np.zeros((50, 3))
        f["data/demo_0/actions"] = np.where(np.arange(50)[:, None] == 25, np.nan, np.ones((50, 7)))
    write_lerobot(tmp / "joints", [read_recordings(DEMOS / "clean.csv")[0]], 60.0)
    info = json.loads((tmp / "joints" / "meta" / "info.json").read_text())
    info["features"]["observation.state"]["names"] = ["shoulder", "elbow", "wrist", "gripper"]
    (tmp / "joints" / "meta" / "info.json").write_text(json.dumps(info))
    return made | {"dupx.csv": "names the column(s) x twice", "longrow.csv": "line 2", "underscore.csv": "line 2",
                   "longfield.csv": "not a CSV file", "structured.npz": "not plain numbers",
                   "datetime.npz": "not plain numbers", "loop.hdf5": "not a readable HDF5",
                   "nan_action.hdf5": "holds NaN", "joints": "do not name x, y, z"}


def _hostile_inline(tmp: Path) -> dict[str, str]:
    """More hostile files, made here: what each refusal says."""
    (tmp / "nohead.csv").write_text("t,x,y\n0,0,0\n")
    (tmp / "words.csv").write_text("t,x,y,z\n0,0,0,zero\n")
    (tmp / "empty.csv").write_text("")
    (tmp / "rec.json").write_text("{}")
    (tmp / "folder").mkdir()
    (tmp / "junk.hdf5").write_bytes(b"not hdf5")
    (tmp / "junk.npz").write_bytes(b"PK not a zip")
    (tmp / "junk.parquet").write_bytes(b"PAR1 junk")
    np.savez(tmp / "nopos.npz", t=np.arange(5.0))
    import h5py

    with h5py.File(tmp / "nodata.hdf5", "w") as f:
        f.create_group("stuff")
    return {"nohead.csv": "lacks the column(s) z", "words.csv": "line 2", "empty.csv": "is empty",
            "rec.json": "unknown format .json", "folder": "without meta/info.json", "junk.hdf5": "not a readable HDF5",
            "junk.npz": "not a readable NPZ", "junk.parquet": "not a readable Parquet",
            "nopos.npz": "lacks the array(s) pos", "nodata.hdf5": "has no group 'data'", "missing.csv": "no such file"}


def test_every_hostile_recording_is_exit_2_in_one_line_and_the_policy_is_untouched(tmp_path, capsys):
    policy = tmp_path / "policy.npz"
    policy.write_bytes(b"the user's policy")
    cases = {str(DEMOS / name): reason for name, reason in HOSTILE.items()}
    cases |= {str(tmp_path / name): reason for name, reason in _hostile_inline(tmp_path).items()}
    cases |= {str(tmp_path / name): reason for name, reason in _hostile_recordings(tmp_path).items()}
    for path, reason in cases.items():
        capsys.readouterr()
        assert main(["train", "--demo", path, "--out", str(policy), "--repeats", "1"]) == 2, path
        out, err = capsys.readouterr()
        assert reason in err and err.startswith("dmptamp: error: ") and err.count("\n") == 1, (path, err)
        assert "Traceback" not in out + err
    assert policy.read_bytes() == b"the user's policy"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".policy")] == []
    from dmptamp.api import default_policy_path  # and without --out: the cached policy stays as it was

    cached = default_policy_path()
    cached.parent.mkdir(parents=True, exist_ok=True)
    cached.write_bytes(b"the cached policy")
    assert main(["train", "--demo", str(DEMOS / "brief.csv")]) == 2
    assert cached.read_bytes() == b"the cached policy"


@pytest.fixture(scope="module")
def from_demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    code = main(["train", "--demo", str(DEMOS / "clean.hdf5"), "--seed", "4",   # the thesis' 10 × 10 optimizations
                 "--out", str(out / "policy.npz"), "--json", str(out / "train.json"), "--figures", str(out / "figs")])
    assert code == 0
    return out


def test_no_output_overwrites_a_recording_and_a_bad_figures_folder_fails_before_training(tmp_path, capsys):
    demo = tmp_path / "rec.csv"
    demo.write_bytes((DEMOS / "clean.csv").read_bytes())
    policy = tmp_path / "policy.npz"
    policy.write_bytes(b"the user's policy")
    (tmp_path / "afile").write_text("")
    for argv in (["--out", str(demo)], ["--out", str(policy), "--json", str(demo)],
                 ["--out", str(policy), "--figures", str(tmp_path / "afile")]):
        capsys.readouterr()
        assert main(["train", "--demo", str(demo), "--repeats", "1", *argv]) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and ("also the file of --demo" in err or "is a file, not a folder" in err), err
    assert demo.read_bytes() == (DEMOS / "clean.csv").read_bytes() and policy.read_bytes() == b"the user's policy"


def test_the_signal_is_read_as_a_person_records_it():
    """A glitch of the gripper signal shorter than 0.1 s is no grasp; a rest of 0.5 s or longer while the
    block is held is cut out of the transfer (the DMP's time base cannot hold it); time stamps closer than a
    millisecond (two merged log topics) are resampled at 1 kHz, not finer."""
    rec = read_recordings(DEMOS / "clean.csv")[0]
    clean = transfer(rec, CFG.n_steps, CFG.n_basis)
    grip = np.array(rec.gripper)
    closed = np.flatnonzero(grip > 0.5)
    grip[closed[len(closed) // 2]] = 0.0
    glitch = transfer(Recording(rec.t, rec.pos, grip, "glitch"), CFG.n_steps, CFG.n_basis)
    assert glitch.duration == pytest.approx(clean.duration, abs=0.02)
    middle = closed[len(closed) // 2]
    t = np.concatenate([rec.t[:middle], rec.t[middle:] + 5.0])   # the hand stands still for 5 s holding the block
    pos = np.vstack([rec.pos[:middle], rec.pos[middle:]])
    held = np.concatenate([grip[:middle] * 0 + rec.gripper[:middle], rec.gripper[middle:]])
    paused = transfer(Recording(np.insert(t, middle, t[middle] - 4.99), np.insert(pos, middle, pos[middle - 1], 0),
                                np.insert(held, middle, 1.0), "paused"), CFG.n_steps, CFG.n_basis)
    assert paused.rests_cut_s > 4.5 and paused.duration == pytest.approx(clean.duration, abs=0.3)
    assert np.abs(paused.positions - clean.positions).max() < 0.005
    twice = Recording(np.sort(np.concatenate([rec.t, rec.t + 1e-6])), np.repeat(rec.pos, 2, axis=0),
                      np.repeat(rec.gripper, 2), "merged")
    assert transfer(twice, CFG.n_steps, CFG.n_basis).duration == pytest.approx(clean.duration, abs=0.05)


def test_a_policy_that_misses_fig_3_5_twice_over_is_refused_and_not_written(monkeypatch, tmp_path, capsys):
    """Learned from a recording, a policy whose heights miss by more than twice the thesis' extreme (6.8 %) is
    refused (exit 2); the generated demonstration's training is not held to it."""
    from dmptamp.experiments import training

    real = training.evaluate_precision

    def worse(*args, **kwargs):
        out = real(*args, **kwargs)
        out[0].d_H[0] = 0.2   # one requested height missed by 20 % of the move
        return out

    monkeypatch.setattr(training, "evaluate_precision", worse)
    policy = tmp_path / "policy.npz"
    policy.write_bytes(b"the user's policy")
    assert main(["train", "--demo", str(DEMOS / "clean.csv"), "--repeats", "1", "--out", str(policy)]) == 2
    [error] = [line for line in capsys.readouterr().err.splitlines() if line.startswith("dmptamp: error: ")]
    assert "misses by d_H max = 20.0 % of the move (the thesis' policy: 6.8 %)" in error
    assert policy.read_bytes() == b"the user's policy"
    assert main(["train", "--repeats", "1", "--out", str(tmp_path / "generated.npz")]) == 0


def test_train_from_a_demonstration_reports_the_fit_and_its_figure(from_demo, capsys):
    summary = json.loads((from_demo / "train.json").read_text())
    demo = summary["demonstration"]
    assert len(demo["recordings"]) == 2 and demo["rms_mm"] <= 2.0
    assert {"source", "cut", "samples", "duration_s", "length_m", "heading_deg", "pitch_deg", "lateral_max_mm",
            "rms_mm", "max_mm"} <= set(demo["recordings"][0])
    # the operator lifts 25–28 mm over 200 mm: the demonstration clears r_c ≈ 0.13 by itself
    assert 0.1 < summary["rc_range"][0] < 0.16 and summary["rc_range"][1] == 1.0
    assert (from_demo / "figs" / "fig2_5_demonstration.png").stat().st_size > 20_000
    # within the thesis' bounds of Fig. 3.5: d_g ≤ 1.6 %, −3.4 % ≤ d_H ≤ 6.8 %
    assert summary["d_g"]["max"] < 0.016 and -0.034 < summary["d_H"]["min"] and summary["d_H"]["max"] < 0.068


def test_a_policy_from_a_demonstration_grounds_no_lower_than_the_demonstration_and_runs(from_demo):
    from dmptamp.api import load_policy, simulate
    from dmptamp.world.grid import GridSpec, Layout, random_task
    from dmptamp.world.task import Task

    policy = load_policy(from_demo / "policy.npz")
    assert policy.rc_range[0] > 0.1 and policy.info["demo_recordings"] == 2
    with pytest.raises(InputError, match="outside the trained range"):
        policy.theta(0.0, 1.0)
    initial, goal = random_task(GridSpec(), 8, np.random.default_rng(3))
    record = simulate(Task(Layout(), initial, goal), policy, seed=3)
    assert record.completed and all(a.success and a.first_attempt and not a.touches for a in record.actions)
    motions = [m for a in record.actions for m in (a.pick, a.place) if m is not None]
    assert len(motions) == 2 * len(record.actions) and min(m.r_c for m in motions) >= policy.rc_range[0]


def test_train_policy_takes_a_demonstration():
    from dmptamp.api import train_policy

    cfg = Config(shaping=ShapingConfig(repeats=1))
    policy = train_policy(cfg, seed=1, demo=DEMOS / "clean.npz")
    assert policy.rc_range[0] > 0.1 and policy.info["demo_recordings"] == 1
