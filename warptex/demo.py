"""`warptex demo`, the default job: the bundled procedural asset, targets rendered and corrupted
(misaligned + hallucinated boxes), `plain` and `multiphase` side by side, a table and a report."""
from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

from .bench import SIZES, markdown_table, run
from .device import resolve_device


# The console table's column names, as people read them (the JSON keys stay as they are).
_HEADERS = {"train_psnr_masked": "train PSNR dB", "train_ssim_masked": "train SSIM",
            "train_flip_masked": "train FLIP", "heldout_psnr_masked": "held-out PSNR dB",
            "heldout_ssim_masked": "held-out SSIM", "texture_psnr": "texture PSNR dB", "wall s": "time s"}


def _readable(table: str) -> str:
    head, rest = table.split("\n", 1)
    cells = [c.strip() for c in head.strip("|").split("|")]
    return "| " + " | ".join(_HEADERS.get(c, c) for c in cells) + " |\n" + rest


def run_demo(out="warptex-demo", device=None, steps=None, progress=True, engine="warp") -> dict:
    """Write the demo into the folder `out`, staged and committed like optimize's OUT
    (`run_folder.RunFolder`): `out` may be new, empty or hold an earlier warptex demo (the README's
    first command, run twice, replaces it as a whole); a folder holding anything else is refused
    before any work, since the demo writes fixed names and has no --force. engine: 'warp' or
    'opengl' (warptex.engines), rendered and optimized through."""
    from .run_folder import DEMO_OUTPUTS, RunFolder

    folder = RunFolder(out, DEMO_OUTPUTS, replace_previous=True, only_replaces="demo").check()
    device = resolve_device(device)
    stage = folder.stage()
    try:
        written = _write_demo(stage, device, steps, progress, engine, shown_out=folder.path)
        folder.commit({"command": "demo"})
    except BaseException:
        folder.abort()
        raise
    return {**written, "report": str(folder.path / Path(written["report"]).name)}


def _write_demo(out: Path, device: str, steps, progress: bool, engine: str, shown_out: Path) -> dict:
    """The demo's files, written into the staging folder `out`; `shown_out`: the output folder the
    printed report path names (the staging folder is moved into it at the end)."""
    from .bench import make
    from .imageio import write_png
    from .outputs import write_outputs
    from .synthetic import evaluate

    t0 = time.perf_counter()
    size = SIZES["quick"] if steps is None else replace(SIZES["quick"], steps=int(steps))
    renderer, case = make(size, device, engine=engine)
    out = Path(out)
    (out / "targets").mkdir(parents=True, exist_ok=True)
    for v, target in enumerate(case.targets):
        write_png(out / "targets" / f"target_{v:03d}.png", target)
    print(f"warptex demo: {len(case.train)} views of {size.resolution}^2, a {size.texture}^2 base color map, "
          f"{size.steps} steps per run, device {device}, engine {engine}")
    rows, results = [], {}
    for name in ("plain", "multiphase"):
        row = run(case, name, size, device, progress=progress, keep_result=True)
        results[name] = row.pop("result")
        rows.append(row)
    start = {"method": "start (degraded)"}
    start.update(evaluate(case, case.start_textures))
    table = _readable(markdown_table([start, *rows]))
    print()
    print(table)
    print(f"\nAgainst clean renders of the true texture, object pixels: train = the {len(case.train)} views "
          f"optimized, held-out = {len(case.heldout)} others; texture PSNR inside the UV islands.")
    metrics = [{k: v for k, v in r.items() if (isinstance(v, (int, float, str)) or v is None) and k != "pixels"}
               for r in [start, *rows]]
    seconds = {r["method"]: r["wall_s"] for r in rows}
    info = {"asset": "the bundled procedural asset (warptex.default_scene, 128^2 maps)",
            "command": "warptex demo" + (f" --steps {steps}" if steps is not None else "") + f" --device {device}"
                       + (f" --engine {engine}" if engine != "warp" else ""),
            "seconds": seconds}
    written = write_outputs(out, renderer.scene, renderer, case.train, case.targets, results["multiphase"],
                            before_textures=case.start_textures, metrics=metrics, masks=case.masks,
                            label="multiphase", compare={"plain": results["plain"]},
                            references=case.clean_train, run_info=info,
                            title="warptex demo: plain vs multiphase on corrupted targets")
    report = Path(shown_out) / Path(written["report"]).name
    print(f"\nreport: {report}  ({time.perf_counter() - t0:.0f} s)")
    return {"rows": rows, "report": written["report"]}
