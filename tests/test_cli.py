"""The CLI contract: JSON keys, one clear line and exit 2 on bad input."""

import json
import subprocess
import sys

import pytest

from bmo3d.cli import main


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "bmo3d", *args], capture_output=True, text=True, timeout=300)


def test_optimize_json_has_the_contract_keys():
    p = run_cli("optimize", "three-peaks", "--agents", "50", "--iterations", "500", "--seed", "1", "--json")
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    for key in ("field", "algorithm", "agents", "iterations", "peaks_total", "peaks_captured",
                "iterations_to_capture_all", "mean_distance_to_peak", "wall_s"):
        assert key in s
    assert s["peaks_total"] == 3 and s["peaks_captured"] == 3
    assert isinstance(s["iterations_to_capture_all"], int)


def test_optimize_gso_and_plot(tmp_path, capsys):
    png = tmp_path / "e.png"
    assert main(["optimize", "three-peaks", "--algorithm", "gso", "--agents", "100", "--iterations", "200",
                 "--plot", str(png), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["algorithm"] == "gso" and s["peaks_captured"] == 3
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_optimize_table_output(capsys):
    assert main(["optimize", "rastrigin", "--agents", "300", "--iterations", "50"]) == 0
    out = capsys.readouterr().out
    assert "peaks_total" in out and "100" in out


@pytest.mark.parametrize("args, needle", [
    (["optimize", "nosuch"], "unknown field"),
    (["optimize", "three-peaks", "--agents", "1"], "--agents"),
    (["optimize", "three-peaks", "--step-size", "0"], "--step-size"),
    (["optimize", "three-peaks", "--b1", "1.5"], "--b1"),
    (["optimize", "three-peaks", "--b2", "1"], "--b2"),
    (["optimize", "three-peaks", "--dim", "3"], "--dim"),
    (["optimize", "three-peaks", "--agents", "x"], "invalid int"),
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
])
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
    from bmo3d.bench_algorithm import bench_algorithm, format_bench

    r = bench_algorithm(counts=(100, 500))
    assert [x["agents"] for x in r["iterations"]] == [100, 500]
    c = r["loop_comparison"]
    assert c["identical_lmates"] is True and c["agents"] == 200
    assert "ms/iteration" in format_bench(r)
