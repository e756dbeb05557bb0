"""Loading a mission (bmo3d.mission.load): overrides, and every class of bad input one line naming the file and
the key; runs too large for the machine refused before they allocate."""

import pytest
from helpers import MISSIONS_DIR

from bmo3d.core.errors import BmoInputError
from bmo3d.mission.load import builtin_missions, load_mission

MISSIONS = MISSIONS_DIR


def test_overrides_change_the_mission():
    m = load_mission("bflybot_one_lamp", ["bmo.step_size=0.05", "vehicles.count=6", "faults=[]"])
    assert m.bmo.step_size == 0.05 and m.vehicles.count == 6
    with pytest.raises(BmoInputError, match="unknown key"):
        load_mission("bflybot_one_lamp", ["bmo.nope=1"])


# --- issue 11: every class of bad mission input is one line naming the file and the key ----------
def _refused(name, overrides, key, capsys, expected=None):
    """``bmo3d run NAME --set ... --iterations 1``, in-process: exit 2, one line, file and key named."""
    from bmo3d.cli.app import main

    once = [] if any(o.startswith("iterations=") for o in overrides) else ["--iterations", "1"]
    argv = ["run", name, *once, "--json"] + [a for o in overrides for a in ("--set", o)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"bmo3d: {builtin_missions()[name]}: {key}: "), lines[0]
    if expected:
        assert expected in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize(
    "name, overrides, key",
    [
        # were tracebacks: an index that is not an integer, an empty array, degenerate sizes, overflow
        ("bflybot_lamps_updown", ["field.sources.0.motion.axis=1.5"], "field.sources[0].motion.axis"),
        ("bflybot_lamps_updown", ["field.sources.0.motion.axis=5"], "field.sources[0].motion.axis"),
        ("bflybot_one_lamp", ["arena.circles.0.rgba=[]"], "arena.circles[0].rgba"),
        ("bflybot_one_lamp", ["arena.circles.0.radius=1e-320"], "arena.circles[0].radius"),
        ("bflybot_one_lamp", ["arena.size=[1e300, 1e300]"], "arena.size[0]"),
        ("bflybot_one_lamp", ["bmo.sense_time_s=1e308"], "bmo.sense_time_s"),
        ("ship_detection", ["field.scene.resolution=inf"], "field.scene.resolution"),
        ("ship_detection", ["field.scene.resolution=1e11"], "arena.size"),
        ("quadrotor_sources", ["field.type=[1]"], "field.type"),
        # hangs: physics per iteration bounded, the fire's CA steps sized before they run
        ("bflybot_one_lamp", ["bmo.sense_time_s=1e7"], "bmo.sense_time_s"),
        ("quadrotor_forest_fire", ["field.burning_for_s=1e12"], "field.burning_for_s"),
        # nonsense accepted silently before
        ("bflybot_one_lamp", ["field.sources.0.position=[100.0, 0.9, 0.6]"], "field.sources[0].position"),
        ("bflybot_lamps_linear", ["field.sources.0.motion.end=[50.0, 1.15]"], "field.sources[0].motion.end"),
        ("quadrotor_sources", ["field.sources.0.position=[1000.0, 5.0]"], "field.sources[0].position"),
        ("waterbot_drift", ["field.patches.0.position=[1e6, 0.0]"], "field.patches[0].position"),
        (
            "bflybot_one_lamp",
            ['vehicles.placement="explicit"', "vehicles.positions=[[0.1, 0.1], [0.2, 0.2], [0.3, 0.3], [90.0, 0.4]]"],
            "vehicles.positions[3]",
        ),
        ("bflybot_one_lamp", ["max_time_s=0"], "max_time_s"),
        ("bflybot_one_lamp", ["max_time_s=-5"], "max_time_s"),
        ("bflybot_one_lamp", ["success.sources_detected=0"], "success.sources_detected"),
        ("bflybot_one_lamp", ["success.sources_detected=-1"], "success.sources_detected"),
        ("bflybot_two_lamps", ["success.sources_detected=3"], "success.sources_detected"),
        ("bflybot_one_lamp", ['faults=[{type = "comms", at_s = 5.0, until_s = 1.0}]'], "faults[0].until_s"),
        ("bflybot_lamp_circle", ["field.sources.0.motion.phase=nan"], "field.sources[0].motion.phase"),
        ("ship_detection", ["field.normalisation.basin_m=nan"], "field.normalisation.basin_m"),
        ("bflybot_lamps_linear", ['field.sources.0.motion.bounce="no"'], "field.sources[0].motion.bounce"),
        ("bflybot_lamps_updown", ["field.sources.0.motion.axis=true"], "field.sources[0].motion.axis"),
        ("bflybot_one_lamp", ["bmo.step_size=true"], "bmo.step_size"),
        ("bflybot_one_lamp", ["vehicles.min_separation=-0.1"], "vehicles.min_separation"),
        ("bflybot_one_lamp", ["sensing.height=-1"], "sensing.height"),
        ("bflybot_one_lamp", ["bmo.uv0=-1"], "bmo.uv0"),
        ("bflybot_one_lamp", ["arena.ceiling=-1"], "arena.ceiling"),
        ("bflybot_one_lamp", ["field.sources.0.position=[0.9, 0.9, -0.5]"], "field.sources[0].position"),
        ("bflybot_one_lamp", ["arena.circles.0.rgba=[1.5, 0.0, 0.0, 1.0]"], "arena.circles[0].rgba[0]"),
        ("bflybot_red_blue", ["field.sources.0.color=[0.5, -0.1, 0.0]"], "field.sources[0].color[1]"),
        # [mavlink] checked on load by bmo3d run
        ("bflybot_one_lamp", ["mavlink.bogus=1"], "mavlink.bogus"),
        ("bflybot_one_lamp", ["mavlink.geofence.radius=nan"], "mavlink.geofence.radius"),
    ],
)
def test_bad_mission_values_are_one_line_naming_file_and_key(name, overrides, key, capsys):
    _refused(name, overrides, key, capsys)


@pytest.mark.parametrize(
    "name, overrides, key, need",
    [
        ("satellites_earthquake", ["vehicles.count=1000000"], "vehicles.count", "TiB of memory"),
        ("quadrotor_forest_fire", ["field.cell_size=0.01"], "field.cell_size", "GiB of memory"),
        (
            "bflybot_one_lamp",
            ["sensing.scan_steps=100000000", 'sensing.model="ldr"'],
            "sensing.scan_steps",
            "GiB of memory",
        ),
        ("bflybot_one_lamp", ["iterations=1000000000"], "iterations", "of memory"),
        ("ship_detection", ["field.scene.size_px=[100000, 100000]"], "field.scene.size_px", "TiB of memory"),
        (  # a lossy radio keeps (N, N) tables (an ideal one, neighbour lists: docs/scale.md)
            "bflybot_one_lamp",
            ["vehicles.count=20000", "arena.size=[100.0, 100.0]", "comms.loss=0.1"],
            "vehicles.count",
            "GiB of memory",
        ),
    ],
)
def test_runs_that_cannot_fit_this_machine_are_refused_before_allocating(name, overrides, key, need, capsys):
    from bmo3d.mission.load import estimate_resources

    line = _refused(name, overrides, key, capsys, expected=need)
    assert "--allow-large" in line
    assert estimate_resources(load_mission(name))["bytes"] < 2**30  # the mission itself is small


def test_allow_large_lets_an_estimate_through(monkeypatch):
    from bmo3d.core import budget as config
    from bmo3d.mission.load import estimate_resources

    big = ["vehicles.count=1000000"]
    with pytest.raises(BmoInputError, match="vehicles.count: .* would need about"):
        load_mission("satellites_earthquake", big)
    monkeypatch.setattr(config, "ALLOW_LARGE", True)
    with pytest.raises(BmoInputError, match="no such mission"):  # gets past the estimate to the next check
        load_mission("no_such_mission", big)
    assert estimate_resources(load_mission("satellites_earthquake", ["vehicles.count=100"]))["bytes"] < 2**30


def test_errors_while_a_mission_is_set_up_name_the_file(capsys):
    # placement can only fail when it is tried: the line still names the file and the key
    _refused("bflybot_one_lamp", ["vehicles.count=400", "vehicles.min_separation=0.5"], "vehicles.count", capsys)


def test_mission_files_that_are_not_utf8_or_nested_too_deep_are_one_line(tmp_path):
    bad = tmp_path / "latin1.toml"
    bad.write_bytes('name = "caf\u00e9"\n'.encode("latin-1"))
    with pytest.raises(BmoInputError, match="not UTF-8"):
        load_mission(bad)
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 5000 + "]" * 5000)
    with pytest.raises(BmoInputError, match="nested too deeply"):
        load_mission(deep)
    with pytest.raises(BmoInputError, match="--set field.x: nested too deeply"):
        load_mission("bflybot_one_lamp", ["field.x=" + "[" * 5000 + "]" * 5000])
