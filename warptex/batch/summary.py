"""The batch summary at the top of OUT: summary.csv and summary.json (one row per job: status,
time, quality figures, error) and index.html linking each job's report.html. Rewritten
atomically after every job, so a killed batch still leaves a summary of what it finished."""
from __future__ import annotations

import csv
import html
import io
from pathlib import Path

from ..imageio import atomic_write, remove_atomic_temporaries
from ..jobs import write_json
from .job import JobResult

FIGURES = ("steps", "loss_start", "loss_end", "objective_end", "optimize_seconds")
COLUMNS = ("name", "status", "seconds", "attempts", "device", "gpu_ids", "host", *FIGURES, "error", "report")
SUMMARY_FILES = ("summary.csv", "summary.json", "index.html")


def rows(results: list[JobResult], out_root) -> list[dict]:
    """One flat row per job (the CSV's columns); `report` is relative to OUT, None when absent."""
    table = []
    for r in results:
        report = None
        if r.status in ("done", "skipped") and (Path(out_root) / r.name / "report.html").exists():
            report = f"{r.name}/report.html"
        row = {"name": r.name, "status": r.status, "seconds": r.seconds, "attempts": r.attempts,
               "device": r.device, "gpu_ids": " ".join(str(g) for g in r.gpu_ids), "host": r.host,
               "error": r.error, "report": report}
        row.update({k: r.figures.get(k) for k in FIGURES})
        table.append(row)
    return table


def counts(results: list[JobResult]) -> dict:
    out = {"jobs": len(results)}
    for status in ("done", "skipped", "failed", "pending"):
        out[status] = sum(r.status == status for r in results)
    return out


def write_summary(out_root, results: list[JobResult], info: dict) -> dict:
    """Write OUT/summary.csv, OUT/summary.json and OUT/index.html; returns their paths."""
    out_root = Path(out_root)
    table = rows(results, out_root)
    paths = {"csv": out_root / "summary.csv", "json": out_root / "summary.json", "html": out_root / "index.html"}

    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in table:
        writer.writerow({k: "" if row[k] is None else row[k] for k in COLUMNS})
    _write_text(paths["csv"], buffer.getvalue())
    write_json(paths["json"], {**info, "counts": counts(results), "jobs": [r.to_dict() for r in results]})
    _write_text(paths["html"], _index_html(table, {**info, **counts(results)}))
    return {k: str(v) for k, v in paths.items()}


def remove_stale_temporaries(out_root) -> None:
    """Remove the summary files' temporaries that a batch killed while rewriting its summary left
    in OUT. Only the batch writes these names, and its lock keeps a second batch out of the
    folder, so none of them is a live writer's; anything else (a user's own dot files) stays."""
    remove_atomic_temporaries(out_root, SUMMARY_FILES)


def _write_text(path: Path, text: str) -> None:
    def write(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8", newline="") as f:
            f.write(text)

    atomic_write(path, write)


def _cell(value) -> str:
    if value is None or value == "":
        return ""
    if isinstance(value, float):
        return f"{value:.4g}"
    return html.escape(str(value))


def _index_html(table: list[dict], info: dict) -> str:
    head = ("name", "status", "seconds", "device", *FIGURES, "error")
    lines = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             "<title>warptex batch</title><style>",
             "body{font:14px/1.4 system-ui,sans-serif;margin:24px;background:#f4f4f6}",
             "table{border-collapse:collapse;background:#fff;font-variant-numeric:tabular-nums}",
             "th,td{border:1px solid #d6d6dc;padding:4px 10px;text-align:right}th{background:#ececf0}",
             "td.text{text-align:left}tr.failed td{background:#fde8e8}tr.pending td{color:#888}",
             "</style></head><body>", "<h1>warptex batch</h1>"]
    summary = ", ".join(f"{info.get(k, 0)} {k}" for k in ("done", "skipped", "failed", "pending"))
    lines.append(f"<p>{info.get('jobs', len(table))} jobs: {html.escape(summary)}; runner "
                 f"{html.escape(str(info.get('runner', '')))}, wall time {_cell(info.get('wall_seconds'))} s.</p>")
    lines.append("<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>")
    for row in table:
        name = html.escape(row["name"])
        if row["report"]:
            name = f'<a href="{html.escape(row["report"])}">{name}</a>'
        cells = [f'<td class="text">{name}</td>', f'<td class="text">{_cell(row["status"])}</td>']
        cells += [f"<td>{_cell(row[k])}</td>" for k in ("seconds",)]
        cells += [f'<td class="text">{_cell(row["device"])}</td>']
        cells += [f"<td>{_cell(row[k])}</td>" for k in FIGURES]
        cells += [f'<td class="text">{_cell(row["error"])}</td>']
        lines.append(f'<tr class="{html.escape(row["status"])}">' + "".join(cells) + "</tr>")
    lines += ["</table>", "</body></html>", ""]
    return "\n".join(lines)
