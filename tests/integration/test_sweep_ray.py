"""Ray for sweeps: a Ray started for a sweep listens on loopback only; the local and Ray engines give the same
table."""

import pytest
from sweep_kit import FAST, comparable_rows

from bmo3d.sweep import SweepSpec, run_sweep

pytestmark = [pytest.mark.slow, pytest.mark.ray]


def test_a_ray_started_for_a_sweep_listens_on_loopback_only():
    ray = pytest.importorskip("ray", reason="ray is not installed (pip install 'bmo3d[ray]')")
    if ray.is_initialized():
        pytest.skip("a Ray is already running in this process")
    import psutil  # vendored by Ray

    from bmo3d.sweep.engines import run_ray

    listening = []
    for _task, record in run_ray([{"x": 1}, {"x": 2}], workers=1, fn=lambda t: {"x": t["x"] + 1}, fresh=False):
        assert record["x"] in (2, 3)
        if not listening:
            mine = {p.pid for p in psutil.Process().children(recursive=True)} | {psutil.Process().pid}
            listening = [
                # psutil's stubs type laddr as addr | tuple[()] (empty for a UNIX socket); an inet one has an address
                c.laddr.ip  # type: ignore[attr-defined]
                for c in psutil.net_connections("inet")
                if c.status == psutil.CONN_LISTEN and c.pid in mine
            ]
    assert listening, "Ray started no listening socket?"
    assert all(ip in ("127.0.0.1", "::1", "::ffff:127.0.0.1") for ip in listening), listening
    assert not ray.is_initialized()


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray", reason="ray is not installed (pip install 'bmo3d[ray]')")
    from bmo3d.sweep.engines import _package_root

    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        logging_level="ERROR",
        object_store_memory=128 * 1024**2,
        runtime_env={"env_vars": {"PYTHONPATH": _package_root(), "OMP_NUM_THREADS": "1"}},
    )
    yield ray
    ray.shutdown()


def test_local_and_ray_give_the_same_table(tmp_path, local_ray):
    for name, spec in [
        ("opt", FAST),
        ("lamp", SweepSpec("bflybot_one_lamp", {"bmo.step_size": ["0.05", "0.2"]}, 2, 3)),
    ]:
        local = run_sweep(spec, tmp_path / f"{name}-local", workers=2, engine="local", progress=False)
        ray = run_sweep(spec, tmp_path / f"{name}-ray", workers=2, engine="ray", progress=False)
        assert local.ok == ray.ok == len(spec.runs())
        assert comparable_rows(tmp_path / f"{name}-local") == comparable_rows(tmp_path / f"{name}-ray")
