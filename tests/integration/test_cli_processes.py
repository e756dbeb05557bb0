"""The command line in its own process (python -m bmo3d): exit status 2 and one line on bad input, JSON on
stdout, output folders, a closed pipe.
"""

import json
import subprocess
import sys

import numpy as np
import pytest
from helpers import MISSIONS_DIR


@pytest.mark.slow
def test_out_dir_holds_trajectories_metrics_and_plots(tmp_path):
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "bmo3d",
            "run",
            "bflybot_one_lamp",
            "--iterations",
            "3",
            "--out",
            str(tmp_path),
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    for key in ("mission", "vehicle", "robots", "iterations", "sim_time_s", "wall_s", "collisions", "sources"):
        assert key in s
    assert set(s["sources"][0]) >= {"robots_within", "detected", "first_detection_s"}
    data = np.load(tmp_path / "trajectories.npz")
    assert data["positions_true"].shape == (3, 4, 3) and data["positions_estimated"].shape == (3, 4, 3)
    assert data["uv"].shape == data["lmates"].shape == (3, 4)
    assert json.loads((tmp_path / "metrics.json").read_text())["iterations"] == 3
    assert (tmp_path / "trajectories.png").stat().st_size > 5000


def test_cli_bad_value_is_one_line_and_exit_2(tmp_path):
    text = (MISSIONS_DIR / "waterbot_drift.toml").read_text().replace("diffusivity = 0.005", "diffusivity = -1.0")
    path = tmp_path / "bad_drift.toml"
    path.write_text(text)
    r = subprocess.run(
        [sys.executable, "-m", "bmo3d", "run", str(path)],
        capture_output=True,
        text=True,
        cwd=MISSIONS_DIR.parent,
        timeout=120,
    )
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "field.diffusivity: expected a number >= 0" in lines[0], r.stderr


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "bmo3d", *args], capture_output=True, text=True, timeout=300)


@pytest.mark.slow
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


@pytest.mark.slow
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


def test_a_closed_pipe_is_not_a_traceback():
    p = subprocess.run(
        f"{sys.executable} -m bmo3d optimize three-peaks --iterations 2 --json | head -c 1",
        shell=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert "Traceback" not in p.stderr, p.stderr


@pytest.mark.parametrize(
    "argv",
    [["sim", "bflybot_one_lamp", "--mavlink", "--duration", "nan"], ["bridge", "satellites_earthquake", "--dry-run"]],
)
def test_from_a_shell_one_line_and_exit_2(argv):
    p = subprocess.run([sys.executable, "-m", "bmo3d", *argv], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr, p.stderr
    assert p.stdout == ""


def test_cli_variant_flag_and_bad_values():
    bad = subprocess.run(
        [sys.executable, "-m", "bmo3d", "optimize", "three-peaks", "--variant", "nich"], capture_output=True, text=True
    )
    assert bad.returncode == 2 and "--variant" in bad.stderr and "Traceback" not in bad.stderr
    neg = subprocess.run(
        [sys.executable, "-m", "bmo3d", "optimize", "three-peaks", "--niche-radius", "-1"],
        capture_output=True,
        text=True,
    )
    assert neg.returncode == 2 and "--niche-radius" in neg.stderr and "Traceback" not in neg.stderr
