"""bmo3d bench physics: a real-time factor per robot kind and count."""


def test_bench_reports_a_factor_per_kind_and_count():
    from bmo3d.bench.physics import bench_physics, format_table

    result = bench_physics({"quadrotor": (2,), "bflybot": (1,)}, sim_seconds=0.02, repeats=1, peer=False)
    assert set(result["real_time_factor"]) == {"quadrotor", "bflybot"}
    assert result["all_effects"]["quadrotor"]["2"] > 0.0 and result["all_effects"]["bflybot"] == {}
    assert set(result["effect"]) == {"ground_effect", "downwash", "wind", "battery"}  # the ones they feel
    assert result["real_time_factor"]["quadrotor"]["2"] > 0.0
    assert result["cpu"]["bare_mujoco"]["bflybot"]["1"] > 0.0 and result["load_average"] >= 0.0
    assert "quadrotor" in format_table(result)
