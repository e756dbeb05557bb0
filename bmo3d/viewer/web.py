"""The static web page of recorded runs: ``web/index.html`` + ``web/runs.json`` + viser's client.

``web/`` in the repository holds the page and the manifest, but not viser's built client (it must
match the viser that wrote the recordings, and it is ~1 MB of minified code): :func:`prepare_web`
copies it from the installed wheel into ``DIR/viser/``. To publish a run::

    bmo3d run MISSION --record web/runs/my-run.viser        # or record_run(sim, n, "web/runs/my-run.viser")
    python -m bmo3d.viewer.web add web web/runs/my-run.viser --title "My run"
    python -m bmo3d.viewer.web prepare web
    cd web && python -m http.server 8000                     # http://127.0.0.1:8000/

then copy ``web/`` to any static host. ``index.html?playbackPath=runs/my-run.viser`` opens one run.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

import viser

from bmo3d.core.errors import BmoInputError

CLIENT_DIR = "viser"
MANIFEST = "runs.json"


def client_build_dir() -> Path:
    """Where the installed viser keeps its built client (a folder with ``index.html``)."""
    d = Path(viser.__file__).resolve().parent / "client" / "build"
    if not (d / "index.html").exists():
        raise BmoInputError(f"viser's built client is missing from {d}: reinstall viser")
    return d


def prepare_web(directory: str | Path) -> Path:
    """Copy viser's client into ``DIRECTORY/viser/`` (replacing an older copy); return that folder.

    Also writes an empty ``runs.json`` when there is none, so a fresh folder works at once.
    """
    web = Path(directory)
    if not web.is_dir():
        raise BmoInputError(f"web: {web} is not a folder")
    target = web / CLIENT_DIR
    if target.exists():
        shutil.rmtree(target)
    shutil.copytree(client_build_dir(), target)
    (target / "VERSION").write_text(f"viser {viser.__version__}\n")
    manifest = web / MANIFEST
    if not manifest.exists():
        manifest.write_text(json.dumps({"runs": []}, indent=2) + "\n")
    return target


def add_run(directory: str | Path, recording: str | Path, title: str | None = None, **info) -> dict:
    """Add (or replace) ``recording`` in ``DIRECTORY/runs.json``; the file must lie under DIRECTORY.

    ``info`` (e.g. ``mission="lamps"``, ``agents=50``, ``iterations=500``) is stored with the entry.
    """
    web, rec = Path(directory).resolve(), Path(recording).resolve()
    if not rec.is_file():
        raise BmoInputError(f"web: no recording at {recording}")
    try:
        rel = rec.relative_to(web).as_posix()
    except ValueError:
        raise BmoInputError(f"web: {recording} must be inside {directory} to be served from it") from None
    manifest = web / MANIFEST
    runs = json.loads(manifest.read_text())["runs"] if manifest.exists() else []
    entry = {
        "title": title or rec.stem,
        "path": rel,
        "bytes": rec.stat().st_size,
        "recorded": time.strftime("%Y-%m-%d", time.localtime(rec.stat().st_mtime)),
        **info,
    }
    runs = [r for r in runs if r.get("path") != rel] + [entry]
    manifest.write_text(json.dumps({"runs": runs}, indent=2) + "\n")
    return entry


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bmo3d.viewer.web", description="the static page of recorded runs")
    sub = p.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("prepare", help="copy viser's client into DIR/viser/")
    a.add_argument("dir")
    b = sub.add_parser("add", help="list a .viser recording in DIR/runs.json")
    b.add_argument("dir")
    b.add_argument("recording")
    b.add_argument("--title")
    args = p.parse_args(argv)
    try:
        if args.cmd == "prepare":
            print(f"viser client copied to {prepare_web(args.dir)}")
        else:
            print(f"added {add_run(args.dir, args.recording, args.title)['path']}")
    except BmoInputError as exc:
        print(f"bmo3d: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
