"""``bmo3d report DIR``: every varying metric of a sweep against each swept parameter, as plots
(mean and standard deviation over seeds) and tables, in one self-contained HTML file.

Booleans count as 0/1, so their mean is a rate (``success`` -> success rate). A metric missing in a run
(``first_detection_s`` of a lamp never reached) is left out of that point's mean; ``n`` says how many
runs the point has. Failed runs are listed, not averaged.
"""

from __future__ import annotations

import base64
import html
import io
import itertools
import math
from pathlib import Path

from bmo3d.core.errors import BmoInputError
from bmo3d.sweep import store
from bmo3d.sweep.task import META_COLUMNS

SKIP = {"seed", "wall_s", "result.seed"}  # the wall time of a run is ``run_wall_s``; seed is the index
MAX_SERIES = 6


def load_rows(folder: str | Path) -> tuple[dict, list[str], list[dict]]:
    """``(sweep.json, columns, rows)`` of a sweep folder (rows sorted by run_id)."""
    folder = Path(folder)
    info = store.read_spec(folder)
    if info is None:
        raise BmoInputError(f"{folder}: not a sweep folder (no {store.SPEC})")
    columns, rows = store.table_rows(store.read_records(folder).values())
    return info, columns, rows


def _num(v):
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, (int, float)) and math.isfinite(v):
        return float(v)
    return None


def metric_columns(columns: list[str], rows: list[dict]) -> list[str]:
    """Numeric or boolean metrics that vary between the successful runs (not echoes of a swept
    parameter), then ``run_wall_s``."""
    ok = [r for r in rows if r["status"] == "ok"]
    out = []
    for c in columns:
        if c in META_COLUMNS or c.startswith("set.") or c in SKIP:
            continue
        values = [r.get(c) for r in ok if r.get(c) is not None]
        if not values or any(_num(v) is None for v in values):
            continue
        if len({_num(v) for v in values}) < 2:
            continue  # constant (where present)
        if f"set.{c}" in columns and all(r.get(c) == r.get(f"set.{c}") for r in ok):
            continue  # the parameter itself, echoed in the run's JSON

        out.append(c)
    return out + ["run_wall_s"]


def _stats(values: list[float]) -> dict:
    n = len(values)
    if n == 0:
        return {"n": 0, "mean": None, "std": None, "min": None, "max": None}
    mean = sum(values) / n
    std = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1)) if n > 1 else 0.0
    return {"n": n, "mean": mean, "std": std, "min": min(values), "max": max(values)}


def aggregate(rows: list[dict], grid: dict[str, list[str]], metric: str, by: list[str] | None = None) -> list[dict]:
    """Mean and spread of ``metric`` over the successful runs of each grid point (or of each value of the
    parameters ``by``, pooling the others), in grid order: ``[{param: value, ..., n, mean, std, min, max}]``."""
    from bmo3d.core.validate import parse_value

    keys = list(by if by is not None else grid)
    out = []
    for combo in itertools.product(*(grid[k] for k in keys)):
        want = {f"set.{k}": parse_value(v) for k, v in zip(keys, combo, strict=True)}
        sel = [r for r in rows if r["status"] == "ok" and all(r.get(c) == v for c, v in want.items())]
        values = [x for x in (_num(r.get(metric)) for r in sel) if x is not None]
        row = dict(zip(keys, (parse_value(v) for v in combo), strict=True))
        out.append({**row, **_stats(values), "runs": len(sel)})
    return out


def _plot(rows, grid, metric) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from bmo3d.core.validate import parse_value

    keys = list(grid)
    fig, axes = plt.subplots(1, max(1, len(keys)), figsize=(4.2 * max(1, len(keys)), 3.1), squeeze=False)
    if not keys:  # seeds only: one bar per seed and the mean
        read = [(r["seed"], _num(r.get(metric))) for r in rows if r["status"] == "ok"]
        ok = [(s, v) for s, v in read if v is not None]
        ax = axes[0][0]
        if ok:
            ax.bar([s for s, _ in ok], [v for _, v in ok], color="tab:blue", alpha=0.7)
            ax.axhline(sum(v for _, v in ok) / len(ok), color="k", lw=1, ls="--", label="mean")
            ax.legend(fontsize=7)
        ax.set_xlabel("seed")
        ax.set_ylabel(metric)
    for ax, p in zip(axes[0], keys, strict=False):  # no keys: one axis, no columns
        xs = [parse_value(v) for v in grid.get(p, [""])]
        numeric = all(_num(x) is not None and not isinstance(x, bool) for x in xs)
        pos = xs if numeric else list(range(len(xs)))
        others = [k for k in grid if k != p]
        n_series = math.prod(len(grid[k]) for k in others) if others else 1
        series = [()] if n_series > MAX_SERIES or not others else list(itertools.product(*(grid[k] for k in others)))
        for combo in series:
            by = [p] + (others if combo else [])
            agg = [
                a
                for a in aggregate(rows, grid, metric, by)
                if all(str(a[k]) == str(parse_value(v)) for k, v in zip(others, combo, strict=True))
            ]
            ys = [a["mean"] for a in agg]
            es = [a["std"] or 0.0 for a in agg]
            pts = [(x, y, e) for x, y, e in zip(pos, ys, es, strict=True) if y is not None]
            if pts:
                label = ", ".join(f"{k}={v}" for k, v in zip(others, combo, strict=True)) or None
                ax.errorbar(
                    [q[0] for q in pts],
                    [q[1] for q in pts],
                    yerr=[q[2] for q in pts],
                    marker="o",
                    capsize=3,
                    label=label,
                )
        if not numeric:
            ax.set_xticks(pos, [str(x) for x in xs])
        ax.set_xlabel(p)
        ax.set_ylabel(metric)
        ax.grid(alpha=0.3)
        if len(series) > 1:
            ax.legend(fontsize=7)
    fig.suptitle(f"{metric}: mean ± std over seeds", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=80)
    plt.close(fig)
    return buf.getvalue()


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return "-" if v is None else html.escape(str(v))


def _html_table(items: list[dict]) -> str:
    if not items:
        return ""
    head = "".join(f"<th>{html.escape(str(k))}</th>" for k in items[0])
    body = "".join("<tr>" + "".join(f"<td>{_fmt(v)}</td>" for v in it.values()) + "</tr>" for it in items)
    return f"<table><tr>{head}</tr>{body}</table>"


def report_data(folder: str | Path, metrics: list[str] | None = None) -> dict:
    """The report's numbers: spec, counts, failures and ``{metric: aggregate(...)}`` (``report --json``)."""
    info, columns, rows = load_rows(folder)
    grid = info["spec"]["grid"]
    chosen = metric_columns(columns, rows) if not metrics else metrics
    unknown = [m for m in chosen if m not in columns]
    if unknown:
        raise BmoInputError(f"--metrics {unknown[0]}: not a column of {folder}; columns: {', '.join(columns)}")
    failed = [{"run_key": r["run_key"], "error": r["error"]} for r in rows if r["status"] != "ok"]
    codes = sorted({code for r in rows if (code := r.get("code"))})
    return {
        "folder": str(folder),
        "spec": info["spec"],
        "runs": len(rows),
        "expected": info.get("runs"),
        "failed": failed,
        "code": codes,
        "metrics": {m: aggregate(rows, grid, m) for m in chosen},
        "_rows": rows,
    }


def make_report(
    folder: str | Path,
    out: str | Path | None = None,
    *,
    png_dir: str | Path | None = None,
    metrics: list[str] | None = None,
) -> Path:
    """Write the HTML report of the sweep in ``folder`` (default ``folder/report.html``); returns its path.
    With ``png_dir`` every plot is also saved there as ``<metric>.png``."""
    folder = Path(folder)
    data = report_data(folder, metrics)
    rows, grid, spec = data.pop("_rows"), data["spec"]["grid"], data["spec"]
    out = Path(out) if out is not None else folder / "report.html"
    if png_dir is not None:
        Path(png_dir).mkdir(parents=True, exist_ok=True)
    parts = [
        f"<h1>Sweep of {html.escape(Path(spec['target']).name)}</h1>",
        f"<p>grid: {html.escape(str(grid))}; seeds 0..{spec['seeds'] - 1}; iterations "
        f"{spec['iterations'] or 'the default'}; {data['runs']} of {data['expected']} runs recorded, "
        f"{len(data['failed'])} failed.</p>",
    ]
    if len(data["code"]) > 1:
        parts.append(
            f"<p><b>Warning:</b> the runs were made with {len(data['code'])} versions of the code "
            f"({', '.join(data['code'])}; column <code>code</code>): compare with care.</p>"
        )
    if data["failed"]:
        parts.append("<h2>Failed runs</h2>" + _html_table(data["failed"]))
    for metric, agg in data["metrics"].items():
        png = _plot(rows, grid, metric)
        if png_dir is not None:
            (Path(png_dir) / f"{metric}.png").write_bytes(png)
        parts.append(
            f"<h2>{html.escape(metric)}</h2><img src='data:image/png;base64,"
            f"{base64.b64encode(png).decode()}' alt='{html.escape(metric)}'>" + _html_table(agg)
        )
    style = (
        "body{font-family:sans-serif;max-width:1200px;margin:2em auto}table{border-collapse:collapse;"
        "margin:.5em 0 2em}td,th{border:1px solid #ccc;padding:2px 8px;font-size:13px;text-align:right}"
    )
    out.write_text(
        f"<!doctype html><html><head><meta charset='utf-8'><title>bmo3d sweep report</title>"
        f"<style>{style}</style></head><body>{''.join(parts)}</body></html>"
    )
    return out
