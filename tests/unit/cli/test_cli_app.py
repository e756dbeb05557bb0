"""The CLI in-process (bmo3d.cli.app): optimize's outputs, flags through one number checker, typed tables
refusing a typo, output paths checked before the run, the lazy packages."""

import json
import subprocess
import sys

import pytest

from bmo3d.cli.app import main


def test_optimize_gso_and_plot(tmp_path, capsys):
    png = tmp_path / "e.png"
    assert (
        main(
            [
                "optimize",
                "three-peaks",
                "--algorithm",
                "gso",
                "--agents",
                "100",
                "--iterations",
                "200",
                "--plot",
                str(png),
                "--json",
            ]
        )
        == 0
    )
    s = json.loads(capsys.readouterr().out)
    assert s["algorithm"] == "gso" and s["peaks_captured"] == 3
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_optimize_table_output(capsys):
    assert main(["optimize", "rastrigin", "--agents", "300", "--iterations", "50"]) == 0
    out = capsys.readouterr().out
    assert "peaks_total" in out and "100" in out


# --- issue 11: flags go through one number checker; paths are checked before the run -----------
def _one_line(argv, capsys):
    code = None
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["optimize", "three-peaks", "--b2", "inf"], "--b2: expected a number > 1"),
        (["optimize", "three-peaks", "--b2", "nan"], "--b2: expected a number > 1"),
        (["optimize", "three-peaks", "--b1", "nan"], "--b1: expected a number in [0, 1]"),
        (["optimize", "three-peaks", "--capture-radius", "nan"], "--capture-radius: expected a number > 0"),
        (["optimize", "three-peaks", "--capture-radius", "0"], "--capture-radius: expected a number > 0"),
        (["optimize", "three-peaks", "--capture-radius", "-1"], "--capture-radius: expected a number > 0"),
        (["optimize", "three-peaks", "--step-size", "inf"], "--step-size: expected a number > 0"),
        (["optimize", "three-peaks", "--agents", "1"], "--agents: expected an integer >= 2"),
        (["optimize", "three-peaks", "--dim", "100000000"], "--dim: expected an integer in [1, 1000]"),
        (["run", "--iterations", "0"], "--iterations: expected an integer >= 1"),
        (["run", "--port", "70000"], "--port: expected an integer in [0, 65535]"),
        (["sweep", "bflybot_one_lamp", "--seeds", "0"], "--seeds: expected an integer >= 1"),
        (["view", "bflybot_one_lamp", "--fps", "nan"], "--fps: expected a number in (0, 1000]"),
    ],
)
def test_bad_flags_are_one_line(argv, expected, capsys):
    assert expected in _one_line(argv, capsys)


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["run", "--set", "mavlink.carot_s=1"], "bflybot_one_lamp.toml: mavlink.carot_s: unknown key; expected one of"),
        (
            ["run", "--set", 'mavlink.geofence.shape="round"'],
            "mavlink.geofence.shape: expected one of 'box', 'cylinder'",
        ),
        (["run", "--set", "mavlink.carrot_s=100"], "mavlink.carrot_s: expected a number in [0.2, 10], got 100"),
        (["run", "--set", "field.sorces=[]"], "bflybot_one_lamp.toml: field.sorces: unknown key; expected one of type"),
        (["run", "--set", 'field.type="lampz"'], "field.type: expected one of 'lamps', 'gaussian'"),
        (["run", "--set", "field.sources.0.motion.sped=1"], "field.sources[0].motion.sped: unknown key"),
        (
            ["run", "bflybot_lamps_linear", "--set", 'field.sources.0.motion.type="spin"'],
            "bflybot_lamps_linear.toml: field.sources[0].motion.type: expected one of 'static', 'linear'",
        ),
        (["run", "ship_detection", "--set", "field.scene.n_shipz=3"], "field.scene.n_shipz: unknown key"),
    ],
)
def test_typed_tables_refuse_a_typo_on_load(argv, expected, capsys):
    """The [field] (and its motions) and [mavlink] tables are typed configs, checked on load."""
    assert expected in _one_line(argv, capsys)


def test_output_paths_are_checked_before_the_run(tmp_path, capsys):
    assert "--plot: " in _one_line(["optimize", "three-peaks", "--plot", str(tmp_path)], capsys)
    folder = tmp_path / "e.png"
    folder.mkdir()
    assert "is a folder" in _one_line(["optimize", "three-peaks", "--plot", str(folder)], capsys)
    assert "does not exist" in _one_line(["optimize", "three-peaks", "--plot", str(tmp_path / "no" / "e.png")], capsys)
    afile = tmp_path / "f.txt"
    afile.write_text("x")
    assert "is a file" in _one_line(["run", "--out", str(afile)], capsys)
    assert "does not exist" in _one_line(["run", "--html", str(tmp_path / "no" / "r.html")], capsys)


def test_optimize_refuses_what_would_run_for_days_unless_allowed(capsys):
    err = _one_line(["optimize", "three-peaks", "--agents", "1000000"], capsys)
    assert "--agents: " in err and "per iteration" in err and "--allow-large" in err
    # allowed, and with no iteration to run, it completes
    assert main(["optimize", "three-peaks", "--agents", "1000000", "--iterations", "0", "--allow-large", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["agents"] == 1_000_000


def test_the_lazy_packages_export_every_listed_name():
    """``__all__`` of the packages that import their names on first use: each name resolves, and
    importing a command module does not load the viewer's server or the MuJoCo backend."""
    import importlib

    for name in ("bmo3d", "bmo3d.viewer", "bmo3d.mavlink"):
        mod = importlib.import_module(name)
        assert all(getattr(mod, n) is not None for n in mod.__all__), name
        with pytest.raises(AttributeError):
            mod.no_such_name  # noqa: B018
    code = (
        "import sys, bmo3d.cli.app; bmo3d.cli.app.build_parser(); "
        "print('viser' in sys.modules, 'mujoco' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.split() == ["False", "False"], out
