"""bmo3d bench physics: a real-time factor per robot kind and count."""

import pytest


def test_bench_reports_a_factor_per_kind_and_count():
    from bmo3d.bench.physics import bench_physics, format_table

    result = bench_physics({"quadrotor": (2,), "bflybot": (1,)}, sim_seconds=0.02, repeats=1, peer=False)
    assert set(result["real_time_factor"]) == {"quadrotor", "bflybot"}
    assert result["all_effects"]["quadrotor"]["2"] > 0.0 and result["all_effects"]["bflybot"] == {}
    assert set(result["effect"]) == {"ground_effect", "downwash", "wind", "battery"}  # the ones they feel
    assert result["real_time_factor"]["quadrotor"]["2"] > 0.0
    assert result["cpu"]["bare_mujoco"]["bflybot"]["1"] > 0.0 and result["load_average"] >= 0.0
    assert "quadrotor" in format_table(result)


@pytest.mark.slow
def test_bench_times_crazyflow_beside_the_crazyflies_of_the_same_count():
    from bmo3d.bench.crazyflow import crazyflow_available
    from bmo3d.bench.physics import bench_physics, format_table

    if not crazyflow_available():
        pytest.skip("crazyflow is not installed (pip install 'bmo3d[compare]')")
    result = bench_physics({"crazyflie": (2,)}, sim_seconds=0.02, repeats=1, effects=True, peer=True, peer_counts=(2,))
    assert result["crazyflow"]["2"] > 0.0 and result["cpu"]["crazyflow"]["2"] > 0.0
    table = format_table(result)
    row = next(line for line in table.splitlines() if line.split()[:2] == ["crazyflow", "2"])
    ratio = result["all_effects"]["crazyflie"]["2"] / result["crazyflow"]["2"]
    assert f"{ratio:.2f}" in row  # bmo3d's Crazyflies over crazyflow's, at the same step and rates
