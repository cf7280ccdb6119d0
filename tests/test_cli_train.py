import json

import numpy as np
import pytest

from dmptamp.cli import main


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("train")
    code = main(["train", "--repeats", "1", "--seed", "4", "--out", str(out / "policy.npz"),
                 "--json", str(out / "train.json"), "--figures", str(out / "figs")])
    assert code == 0
    return out


def test_train_writes_policy_json_and_figures(trained):
    summary = json.loads((trained / "train.json").read_text())
    for key in ("seed", "optimizations", "pi2_seconds", "policy_seconds", "total_seconds", "d_g", "d_H"):
        assert key in summary
    assert summary["seed"] == 4
    assert set(summary["d_H"]) == {"mean", "max", "min"} and set(summary["d_g"]) == {"mean", "max"}
    first = summary["optimizations"][0]
    assert {"pair", "repeat", "iterations", "seconds", "converged"} <= set(first)
    assert len(summary["optimizations"]) == 10
    figs = sorted(p.name for p in (trained / "figs").iterdir())
    assert figs == ["fig2_3_optimization.png", "fig3_4_pi2_effort.png", "fig3_5_precision.png", "fig3_6_shapes.png"]
    assert all((trained / "figs" / f).stat().st_size > 10_000 for f in figs)


def test_trajectory_json(trained, capsys):
    capsys.readouterr()
    code = main(["trajectory", "--rc", "0.4", "--rl", "0.3", "--start", "0.1", "0.2", "0.02",
                 "--goal", "0.3", "0.35", "0.02", "--policy", str(trained / "policy.npz"), "--json", "-"])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    pos = np.array(data["positions"])
    assert pos.shape == (201, 3)
    assert np.allclose(pos[0], [0.1, 0.2, 0.02]) and np.linalg.norm(pos[-1] - [0.3, 0.35, 0.02]) < 1e-3
    assert pos[:, 2].max() > 0.02 + 0.3 * 0.25
    assert data["r_c"] == 0.4 and data["r_L"] == 0.3


def test_trajectory_default_policy_comes_from_the_cache(capsys):
    assert main(["train", "--repeats", "1", "--seed", "1"]) == 0
    capsys.readouterr()
    assert main(["trajectory", "--rc", "0.2", "--rl", "1", "--json", "-"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["start"] == [0, 0, 0] and data["goal"] == [0.15, 0, 0]


def run_cli(argv):
    """main() as the shell sees it: argparse's own errors exit through SystemExit."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


@pytest.mark.parametrize("argv, message", [
    (["trajectory", "--rc", "0.2", "--rl", "1"], "no policy file"),
    (["trajectory", "--rc", "1.5", "--rl", "1", "--policy", "{p}"], "outside the trained range"),
    (["trajectory", "--rc", "0.5", "--rl", "0.45", "--policy", "{p}"], "not trained"),
    (["trajectory", "--rc", "0.5", "--rl", "0.5", "--start", "0", "0", "0", "--goal", "0", "0", "0", "--policy", "{p}"],
     "coincide"),
    (["trajectory", "--rc", "inf", "--rl", "0.5"], "finite"),
    (["trajectory", "--rl", "0.5"], "required"),
    (["train", "--repeats", "0"], "at least 1"),
    (["train", "--seed", "-3"], "seed"),
    (["train", "--config", "/nonexistent/x.toml"], "cannot read config"),
])
def test_bad_input_is_one_line_and_exit_code_2(trained, capsys, argv, message):
    argv = [a.replace("{p}", str(trained / "policy.npz")) for a in argv]
    code = run_cli(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert message in err and "Traceback" not in err and len(err.splitlines()) == 1


def test_bad_config_files_are_refused(tmp_path, capsys):
    cases = {"syntax.toml": "[pi2\nn_samples = 3", "section.toml": "[nope]\nx = 1",
             "key.toml": "[pi2]\nsamples = 3", "type.toml": "[pi2]\nn_samples = 'ten'",
             "range.toml": "[dmp]\nduration = -1.0", "nan.toml": "[dmp]\nalpha = nan",
             "huge.toml": "[dmp]\nn_steps = 1000000000000"}
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
        assert main(["train", "--config", str(tmp_path / name)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("dmptamp: error:") and len(err.splitlines()) == 1, name


def test_corrupt_policy_is_refused_and_left_alone(tmp_path, capsys):
    path = tmp_path / "policy.npz"
    path.write_bytes(b"\x00garbage")
    assert main(["trajectory", "--rc", "0.2", "--rl", "1", "--policy", str(path)]) == 2
    assert "corrupt" in capsys.readouterr().err
    assert path.read_bytes() == b"\x00garbage"


def test_unwritable_output_is_refused_without_traceback(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = main(["train", "--repeats", "1", "--out", str(blocker / "sub" / "policy.npz")])
    err = capsys.readouterr().err
    assert code == 2 and "cannot write" in err and "Traceback" not in err
