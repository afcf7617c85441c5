"""The output folder of a run: staged, committed whole, marked complete last, never touching a file
warptex did not write.

A run writes into a staging folder inside OUT (`OUT/.warptex-staging-<pid>-<n>/`). Committing
writes the manifest `OUT/.warptex-run.json` as incomplete (listing the previous run's files and
the new ones), removes the previous run's files, moves the new ones into place, and rewrites the
manifest as complete: the manifest with `"complete": true` is the completion marker, written
last. A folder killed at any point is recognized: a staging folder or an incomplete manifest means
an interrupted run, and every file it lists is known to be warptex's.

A file counts as warptex's when the manifest lists it with its size and modification time: a
target the user dropped over a rendered view_000.png is the user's, and is never overwritten or
deleted (a run whose outputs would land on it is refused before any work).
"""
from __future__ import annotations

import fnmatch
import json
import os
import shutil
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from .errors import WarptexError

MANIFEST = ".warptex-run.json"
STAGING_PREFIX = ".warptex-staging-"
_STAGING_MARK = ".warptex-staging"  # inside a staging folder: the folder is warptex's to delete

# The paths (relative, '/'-separated, fnmatch patterns: '*' crosses folders) each job writes.
OPTIMIZE_OUTPUTS = ("optimized.glb", "grids.npz", "history.json", "convergence.png", "report.html",
                    "textures/*.png", "textures/*.exr", "uncertainty/uncertainty_*.png", "warped/warped_*.png",
                    "warped/grid_*.png", "views/target_*.png", "views/reference_*.png", "views/before_*.png",
                    "views/after_*.png", "views/diff_*.png", "views/refdiff_*.png")
RENDER_OUTPUTS = ("transforms.json", "view_*.png", "view_*.exr")
DEMO_OUTPUTS = OPTIMIZE_OUTPUTS + ("targets/target_*.png",)


def current_umask() -> int:
    """The process umask, read without changing it where the system allows (Linux /proc)."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _stamp(path: Path) -> list[int]:
    st = path.stat()
    return [st.st_size, st.st_mtime_ns]


def _walk_files(root: Path, skip_staging: bool = True) -> list[str]:
    """Relative '/'-paths of every non-folder entry under root (links included, not followed)."""
    found = []
    for folder, dirs, files in os.walk(root):
        rel = Path(folder).relative_to(root)
        if skip_staging and rel == Path("."):
            dirs[:] = [d for d in dirs if not d.startswith(STAGING_PREFIX)]
        for name in files + [d for d in dirs if os.path.islink(os.path.join(folder, d))]:
            found.append((rel / name).as_posix())
    return sorted(found)


def _read_manifest(out: Path) -> dict | None:
    try:
        meta = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(meta, dict) or not isinstance(meta.get("files"), dict):
        return None
    return meta


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


@dataclass
class RunFolder:
    """OUT of one job. `check()` before any work, `stage()` for the folder to write into,
    `commit()` when everything is written, `abort()` on failure.

    outputs: the job's output patterns (OPTIMIZE_OUTPUTS ...). force: replace a previous complete
    run (`replace_previous=True` always does, for `render`). only_replaces: a command name (the
    demo's, which writes fixed names and has no --force): OUT must be new, empty, or hold only a
    previous run of that command; any file warptex did not write, or another command's run, is
    refused. inputs: files the job reads; one inside OUT is refused (the run would replace or
    delete it).
    """

    out: str
    outputs: tuple[str, ...]
    force: bool = False
    replace_previous: bool = False
    only_replaces: str | None = None
    inputs: tuple = ()
    path: Path = field(init=False)
    staging: Path | None = field(init=False, default=None)
    _created: bool = field(init=False, default=False)
    _previous: dict = field(init=False, default_factory=dict)  # relpath -> [size, mtime_ns] of ours
    _stale_staging: list = field(init=False, default_factory=list)  # staging folders of killed runs
    _warned: bool = field(init=False, default=False)

    def __post_init__(self):
        if not str(self.out).strip():
            raise WarptexError("empty path; give the output folder's path", "--out ''")
        self.path = Path(self.out)

    # ------------------------------------------------------------------ checks
    def check(self) -> RunFolder:
        """Every check that can fail, before any work and without creating anything."""
        path, out = self.path, self.out
        if path.exists() and not path.is_dir():
            raise WarptexError("output path exists and is not a folder", out)
        self._check_inputs()
        if not path.exists():
            ancestor = path.absolute().parent
            while not ancestor.exists():
                ancestor = ancestor.parent
            if not ancestor.is_dir():
                raise WarptexError(f"cannot create the output folder: {ancestor} is not a folder", out)
            if not os.access(ancestor, os.W_OK | os.X_OK):
                raise WarptexError(f"cannot create the output folder: {ancestor} is not writable", out)
            return self
        if not os.access(path, os.W_OK | os.X_OK):
            raise WarptexError("output folder is not writable", out)
        manifest = _read_manifest(path)
        listed = manifest["files"] if manifest else {}
        ours, theirs = {}, []
        for rel in _walk_files(path):
            if rel == MANIFEST and manifest is not None:
                continue
            p = path / rel
            stamp = listed.get(rel)
            if stamp is not None and not p.is_symlink() and p.is_file() and _stamp(p) == list(stamp):
                ours[rel] = stamp
            else:
                theirs.append(rel)
        staging = [d for d in path.iterdir() if d.name.startswith(STAGING_PREFIX) and d.is_dir()]
        complete = bool(manifest and manifest.get("complete")) and not staging
        interrupted = bool(staging) or (manifest is not None and not manifest.get("complete"))
        if (MANIFEST in theirs) or any(not (d / _STAGING_MARK).is_file() for d in staging):
            raise WarptexError(f"holds a {MANIFEST} or {STAGING_PREFIX}* that warptex did not write; "
                               "choose another --out", out)
        if self.only_replaces is not None:
            if theirs:
                raise WarptexError(f"output folder is not empty and holds no earlier warptex {self.only_replaces} "
                                   f"({theirs[0]} was not written by warptex); choose another --out", out)
            previous = manifest.get("command") if manifest else None
            if ours and previous != self.only_replaces:
                raise WarptexError(f"output folder holds a warptex {previous or 'run'}, not an earlier "
                                   f"{self.only_replaces}; choose another --out", out)
        clash = [rel for rel in theirs if any(fnmatch.fnmatchcase(rel, pat) for pat in self.outputs)]
        if not self.force and not self.replace_previous:
            if theirs:
                raise WarptexError("output folder is not empty (use --force to write into it; files "
                                   "warptex did not write are kept)", out)
            if ours and complete:
                raise WarptexError("output folder holds a previous warptex run (use --force to replace it)", out)
        if clash:
            raise WarptexError(f"{clash[0]} is in the way of this run's outputs and was not written by warptex "
                               f"(or was changed since){f' (and {len(clash) - 1} more)' if len(clash) > 1 else ''}; "
                               "warptex never overwrites it: move it or choose another --out", out)
        if interrupted and not self._warned:
            self._warned = True
            warnings.warn(f"{out}: holds an incomplete warptex run (interrupted while writing); it is replaced",
                          stacklevel=2)
        self._previous = ours
        self._stale_staging = staging
        return self

    def _check_inputs(self) -> None:
        root = os.path.realpath(self.path)
        for item in self.inputs:
            if item is None:
                continue
            real = os.path.realpath(item)
            if real == root or real.startswith(root.rstrip(os.sep) + os.sep):
                raise WarptexError(f"is inside the output folder {self.out}, which this run replaces; "
                                   "choose another --out", item)

    # ------------------------------------------------------------------ writing
    def stage(self) -> Path:
        """Create OUT (if needed) and a fresh staging folder in it; returns the staging folder."""
        try:
            if not self.path.exists():
                self.path.mkdir(parents=True)
                self._created = True
            for old in self._stale_staging:
                pid = old.name[len(STAGING_PREFIX):].split("-")[0]
                if not (pid.isdigit() and int(pid) != os.getpid() and _pid_alive(int(pid))):
                    shutil.rmtree(old, ignore_errors=True)
            for n in range(1000):
                candidate = self.path / f"{STAGING_PREFIX}{os.getpid()}-{n}"
                try:
                    candidate.mkdir()
                except FileExistsError:
                    continue
                break
            (candidate / _STAGING_MARK).write_text("warptex writes this run here; it is moved into place at the end\n")
        except OSError as exc:
            raise WarptexError(f"cannot create the output folder: {exc.strerror or exc}", self.out) from None
        self.staging = candidate
        return candidate

    def commit(self, info: dict | None = None) -> list[str]:
        """Replace the previous run by the staged one; returns the relative paths written."""
        if self.staging is None:
            raise RuntimeError("commit() before stage()")
        staging, out = self.staging, self.path
        mode = 0o666 & ~current_umask()
        new = {}
        for rel in _walk_files(staging, skip_staging=False):
            if rel == _STAGING_MARK:
                continue
            p = staging / rel
            # temp files are created 0600 by some writers (mkstemp): outputs follow the umask
            os.chmod(p, mode)
            new[rel] = _stamp(p)
        for rel in new:  # defensive: the check() ran before the work; files may have appeared since
            target = out / rel
            if (target.exists() or target.is_symlink()) and rel not in self._previous:
                raise WarptexError(f"{rel} appeared during the run and was not written by warptex; not "
                                   "overwritten (this run's files are left in " f"{staging.name})", self.out)
        self._write_manifest({**self._previous, **new}, complete=False, info=info)
        for rel in self._previous:
            if rel not in new:
                try:
                    (out / rel).unlink()
                except FileNotFoundError:
                    pass
        for rel in new:
            target = out / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(staging / rel, target)
        self._remove_empty_folders({*self._previous, *new})
        shutil.rmtree(staging, ignore_errors=True)
        self.staging = None
        self._write_manifest(new, complete=True, info=info)
        return sorted(new)

    def abort(self) -> None:
        """Remove the staging folder (and OUT, when this run created it and it is empty again)."""
        if self.staging is not None:
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging = None
        if self._created:
            try:
                self.path.rmdir()
            except OSError:
                pass

    def _remove_empty_folders(self, rels) -> None:
        folders = sorted({p for rel in rels for p in Path(rel).parents if p != Path(".")},
                         key=lambda p: len(p.parts), reverse=True)
        for folder in folders:
            try:
                (self.path / folder).rmdir()  # only when empty: a user's file keeps its folder
            except OSError:
                pass

    def _write_manifest(self, files: dict, complete: bool, info: dict | None) -> None:
        from . import __version__
        from .imageio import atomic_write

        meta = {"warptex": __version__, "complete": complete, **(info or {}), "files": files}
        text = json.dumps(meta, indent=1, sort_keys=False)

        def write(tmp: str) -> None:
            with open(tmp, "w", encoding="utf-8") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())

        atomic_write(self.path / MANIFEST, write)
