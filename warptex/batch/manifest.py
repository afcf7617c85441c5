"""A batch's jobs: one `warptex optimize` each, read from a manifest (JSON lines or CSV) or from
a folder of `<name>/{asset.glb, views/transforms.json}`.

A problem with one line of the manifest (a missing key, an unknown option, a duplicate name) fails
that job only: it is recorded on the Job and reported in the summary, and the other jobs run.
Only a manifest that cannot be read at all is an error of the whole batch.
"""
from __future__ import annotations

import csv
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import WarptexError

# Keys of a manifest line that are not options of `warptex optimize`.
JOB_KEYS = ("name", "asset", "cameras")
# Options the batch sets itself: the output folder, the device and the quiet job progress.
RUNNER_OPTIONS = ("asset", "cameras", "out", "force", "quiet", "device", "help")
# Files the batch writes at the top of its output folder: no job may take these names.
RESERVED_NAMES = ("summary.csv", "summary.json", "index.html")
ASSET_NAMES = ("asset.glb", "asset.gltf", "asset.obj")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
_TRUE, _FALSE = ("1", "true", "yes", "on"), ("", "0", "false", "no", "off")


@dataclass
class Job:
    """One optimization of the batch.

    name: its output folder under the batch's OUT (letters, digits, '.', '_', '-').
    asset: path of the GLB / glTF / OBJ (absolute), or 'default' (the bundled procedural asset).
    cameras: path of the transforms.json whose frames name the targets (absolute), or its folder.
    options: `warptex optimize` options by their long name with '_' ({"steps": 50,
        "preset": "plain", "fill_unseen": True, "maps": ["base_color"]}).
    source: where the job was written ('jobs.jsonl:3'), for error messages.
    error: a problem of its manifest line; a job with one fails without running.
    """

    name: str
    asset: str
    cameras: str
    options: dict = field(default_factory=dict)
    source: str = ""
    error: str | None = None

    def spec(self) -> dict:
        """What the job computes: a complete job is redone by --resume when this changed."""
        return {"asset": self.asset, "cameras": self.cameras, "options": dict(sorted(self.options.items()))}


def optimize_option_names() -> dict:
    """{option name with '_': its action} of `warptex optimize`, less the ones the batch sets."""
    parser = optimize_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices["optimize"]
    return {a.dest: a for a in sub._actions if a.dest not in RUNNER_OPTIONS}


def optimize_parser():
    """The `warptex optimize` parser of cli.py, raising WarptexError instead of exiting, so that a
    manifest's option is checked by exactly the rules of the command line."""
    import argparse

    from ..cli import _add_optimize

    class RaisingParser(argparse.ArgumentParser):
        def error(self, message):
            raise WarptexError(message)

        def exit(self, status=0, message=None):
            raise WarptexError((message or "").strip() or "invalid options")

    parser = RaisingParser(prog="warptex", add_help=False)
    sub = parser.add_subparsers(dest="command")
    _add_optimize(sub)
    return parser


def option_argv(options: dict) -> list[str]:
    """Manifest options -> `warptex optimize` arguments: True -> the flag, False / None -> left
    out, a list -> comma-joined (as --maps takes it), anything else -> its text."""
    actions = optimize_option_names()
    argv = []
    for key, value in options.items():
        action = actions[key]
        flag = next(s for s in action.option_strings if s.startswith("--"))
        if action.nargs == 0:  # store_true
            if _as_bool(value, key):
                argv.append(flag)
            continue
        if value is None:
            continue
        if isinstance(value, (list, tuple)):
            value = ",".join(str(v) for v in value)
        argv += [flag, str(value)]
    return argv


def _as_bool(value, key) -> bool:
    if isinstance(value, bool):
        return value
    text = str(value).strip().lower()
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    raise WarptexError(f"option {key!r} is a switch: true or false, got {value!r}")


def load_manifest(path) -> list[Job]:
    """The jobs of a manifest: a CSV file (a header row of keys), JSON lines (one object a line;
    blank lines and lines starting with '#' are skipped), or a folder of jobs.

    Keys: `asset` and `cameras` (required; paths relative to the manifest's folder), `name`
    (default: the asset's file name without suffix), and any `warptex optimize` option
    (`steps`, `preset`, `maps`, `init`, `seed`, `fill_unseen`, ...; '-' or '_').
    A folder holds one sub-folder per job: `<name>/asset.glb` (or .gltf, .obj),
    `<name>/views/transforms.json`, and optionally `<name>/options.json` with the options.
    """
    path = Path(path)
    if not path.exists():
        raise WarptexError("manifest not found", path)
    if path.is_dir():
        rows = _folder_rows(path)
    elif path.suffix.lower() == ".csv":
        rows = _csv_rows(path)
    else:
        rows = _jsonl_rows(path)
    if not rows:
        raise WarptexError("the manifest names no job", path)
    return _jobs(rows, path.parent if path.is_file() else path)


def jobs_from_dicts(items, base=".") -> list[Job]:
    """Jobs from dicts written like manifest lines (paths relative to `base`)."""
    return _jobs([(f"job {i}", dict(item), None) for i, item in enumerate(items)], Path(base))


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise WarptexError(f"cannot read the manifest: {getattr(exc, 'strerror', None) or exc}", path) from None


def _jsonl_rows(path: Path) -> list:
    rows = []
    for number, line in enumerate(_read_text(path).splitlines(), 1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        source = f"{path}:{number}"
        try:
            item = json.loads(text)
        except json.JSONDecodeError as exc:
            rows.append((source, {}, f"not valid JSON ({exc.msg})"))
            continue
        if not isinstance(item, dict):
            rows.append((source, {}, "a manifest line must be a JSON object"))
            continue
        rows.append((source, item, None))
    return rows


def _csv_rows(path: Path) -> list:
    lines = _read_text(path).splitlines()
    reader = csv.reader(lines)
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        return []
    if "asset" not in header:
        raise WarptexError("the CSV manifest's first row must name its columns (asset, cameras, ...)", path)
    rows = []
    for record in reader:
        number = reader.line_num
        if not any(cell.strip() for cell in record):
            continue
        source = f"{path}:{number}"
        if len(record) != len(header):
            rows.append((source, {}, f"{len(record)} cells but the header has {len(header)} columns"))
            continue
        # Empty cells are options not given; CSV has no types, the optimize parser reads the text.
        item = {k: v.strip() for k, v in zip(header, record) if v.strip() != ""}
        rows.append((source, item, None))
    return rows


def _folder_rows(folder: Path) -> list:
    rows = []
    for sub in sorted(p for p in folder.iterdir() if p.is_dir() and not p.name.startswith(".")):
        assets = [sub / n for n in ASSET_NAMES if (sub / n).is_file()]
        views = sub / "views" / "transforms.json"
        if not assets and not views.exists():
            continue  # not a job folder
        source = str(sub)
        item = {"name": sub.name, "asset": str(assets[0]) if assets else str(sub / ASSET_NAMES[0]),
                "cameras": str(views)}
        options = sub / "options.json"
        if options.exists():
            try:
                extra = json.loads(options.read_text(encoding="utf-8"))
            except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
                rows.append((str(options), {"name": sub.name}, f"cannot read the options: {exc}"))
                continue
            if not isinstance(extra, dict):
                rows.append((str(options), {"name": sub.name}, "the options must be a JSON object"))
                continue
            item = {**extra, **item}
        rows.append((source, item, None))
    return rows


def _jobs(rows, base: Path) -> list[Job]:
    actions = optimize_option_names()
    jobs, used = [], {}
    for index, (source, item, problem) in enumerate(rows):
        item = {str(k).strip().replace("-", "_"): v for k, v in item.items()}
        name = item.get("name")
        asset, cameras = item.get("asset"), item.get("cameras")
        if problem is None:
            missing = [k for k in ("asset", "cameras") if not isinstance(item.get(k), str) or not item[k].strip()]
            unknown = sorted(k for k in item if k not in JOB_KEYS and k not in actions)
            if missing:
                problem = f"missing {' and '.join(repr(k) for k in missing)} (a path)"
            elif unknown:
                problem = (f"unknown option(s) {', '.join(unknown)}; options are "
                           f"{', '.join(sorted(actions))}")
        if name is None and isinstance(asset, str) and asset.strip() and asset != "default":
            name = Path(asset).stem
        name = str(name).strip() if name is not None else f"job{index + 1:03d}"
        if problem is None:
            if not _NAME.match(name) or name in RESERVED_NAMES:
                problem = (f"job name {name!r} cannot be a folder name (letters, digits, '.', '_', '-', "
                           f"not {', '.join(RESERVED_NAMES)})")
            elif name in used:
                problem = f"job name {name!r} is already used by {used[name]}"
        if problem is None:
            used[name] = source
        options = {k: v for k, v in item.items() if k not in JOB_KEYS}
        jobs.append(Job(name=name, asset=_resolve(asset, base, default_ok=True), cameras=_resolve(cameras, base),
                        options=options, source=source, error=None if problem is None else f"{source}: {problem}"))
    return jobs


def _resolve(value, base: Path, default_ok: bool = False) -> str:
    # Absolute paths: a job may run in another process, on another node, from another folder.
    if not isinstance(value, str) or not value.strip():
        return ""
    value = value.strip()
    if default_ok and value == "default":
        return value
    return str((base / Path(value).expanduser()).absolute())
