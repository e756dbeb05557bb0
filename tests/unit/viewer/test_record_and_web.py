"""Recordings and the web page (bmo3d.viewer.record, bmo3d.viewer.web) without a browser."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bmo3d.viewer.testing import StandInMissionRun


def test_record_run_writes_viser_and_html(tmp_path):
    out = record_run_small(tmp_path)
    assert out["frames"] == 5 and Path(out["viser"]).stat().st_size > 1000
    html = Path(out["html"]).read_text()
    assert "__VISER_EMBED_DATA__" in html and html.lstrip().lower().startswith("<!doctype html")


def record_run_small(tmp_path):
    from bmo3d.viewer.record import record_run

    return record_run(StandInMissionRun(count=4), 5, tmp_path / "r.viser", tmp_path / "r.html")


def test_record_run_rejects_bad_input(tmp_path):
    from bmo3d.core.errors import BmoInputError
    from bmo3d.viewer.record import record_run

    with pytest.raises(BmoInputError):
        record_run(StandInMissionRun(count=2), 5)
    with pytest.raises(BmoInputError):
        record_run(StandInMissionRun(count=2), 5, tmp_path / "missing" / "r.viser")


def test_prepare_web_and_add_run(tmp_path):
    from bmo3d.core.errors import BmoInputError
    from bmo3d.viewer.web import add_run, prepare_web

    client = prepare_web(tmp_path)
    assert (client / "index.html").exists()
    rec = tmp_path / "runs" / "a.viser"
    rec.parent.mkdir()
    rec.write_bytes(b"x" * 10)
    entry = add_run(tmp_path, rec, title="A", agents=3)
    assert entry["path"] == "runs/a.viser"
    add_run(tmp_path, rec, title="A again")
    runs = json.loads((tmp_path / "runs.json").read_text())["runs"]
    assert [r["title"] for r in runs] == ["A again"]
    with pytest.raises(BmoInputError):
        add_run(tmp_path / "runs", tmp_path / "elsewhere.viser")
