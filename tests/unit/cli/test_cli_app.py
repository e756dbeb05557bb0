"""The CLI contract: JSON keys, one clear line and exit 2 on bad input."""

import json
import subprocess
import sys

import pytest

from bmo3d.cli.app import main


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "bmo3d", *args], capture_output=True, text=True, timeout=300)


def test_optimize_json_has_the_contract_keys():
    p = run_cli("optimize", "three-peaks", "--agents", "50", "--iterations", "500", "--seed", "1", "--json")
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    for key in (
        "field",
        "algorithm",
        "agents",
        "iterations",
        "peaks_total",
        "peaks_captured",
        "iterations_to_capture_all",
        "mean_distance_to_peak",
        "wall_s",
    ):
        assert key in s
    assert s["peaks_total"] == 3 and s["peaks_captured"] == 3
    assert isinstance(s["iterations_to_capture_all"], int)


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


@pytest.mark.parametrize(
    "args, needle",
    [
        (["optimize", "nosuch"], "unknown field"),
        (["optimize", "three-peaks", "--agents", "1"], "--agents"),
        (["optimize", "three-peaks", "--step-size", "0"], "--step-size"),
        (["optimize", "three-peaks", "--b1", "1.5"], "--b1"),
        (["optimize", "three-peaks", "--b2", "1"], "--b2"),
        (["optimize", "three-peaks", "--dim", "3"], "--dim"),
        (["optimize", "three-peaks", "--agents", "x"], "--agents: expected an integer"),
        (["run", "nosuch_mission"], "no such mission"),
        (["run", "--set", "bmo.stepsize=3"], "bmo.stepsize: unknown key"),
        (["run", "--set", "bmo.step_size=-1"], "bmo.step_size"),
        (["run", "--set", "vehicles.count=many"], "vehicles.count: expected an integer"),
        (["run", "--iterations", "0"], "--iterations"),
        (["run", "--seed", "-1"], "--seed"),
        (["optimize", "three-peaks", "--seed", "-1"], "--seed"),
        (["run", "--set", "arena.shape=sphere"], "sphere arena holds point agents"),
        (["run", "--set", "bmo.adaptive_step=true", "--set", "bmo.min_step=1.0"], "bmo.min_step"),
        (["run", "--set", 'vehicles.placement="grid"', "--set", "vehicles.count=100"], "does not fit"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, needle):
    p = run_cli(*args)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert needle in lines[0]
    assert "Traceback" not in p.stderr


def test_mission_file_errors_name_file_and_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[vehicles]\ntype = "bflybot"\ncount = 4\n')  # no [field]
    p = run_cli("run", str(bad))
    assert p.returncode == 2 and "bad.toml: field: missing" in p.stderr
    bad.write_text('name = "x"\n[vehicles]\ntype = "tank"\ncount = 4\n[field]\ntype = "lamps"\n')
    p = run_cli("run", str(bad))
    assert p.returncode == 2 and "vehicles.type: expected one of" in p.stderr
    bad.write_text("name = \n")
    p = run_cli("run", str(bad))
    assert p.returncode == 2 and "not valid TOML" in p.stderr


def test_bench_algorithm_small(monkeypatch):
    from bmo3d.bench.algorithm import bench_algorithm, format_bench

    r = bench_algorithm(counts=(100, 500))
    assert [x["agents"] for x in r["iterations"]] == [100, 500]
    c = r["loop_comparison"]
    assert c["identical_lmates"] is True and c["agents"] == 200
    assert "ms/iteration" in format_bench(r)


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


def test_a_closed_pipe_is_not_a_traceback():
    p = subprocess.run(
        f"{sys.executable} -m bmo3d optimize three-peaks --iterations 2 --json | head -c 1",
        shell=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert "Traceback" not in p.stderr, p.stderr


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
