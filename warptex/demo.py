"""`warptex demo`, the default job: the bundled procedural asset, targets rendered and corrupted
(misaligned + hallucinated boxes), `plain` and `multiphase` side by side, a table and a report."""
from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

from .bench import SIZES, markdown_table, run
from .device import resolve_device


def run_demo(out="warptex-demo", device=None, steps=None, progress=True, engine="warp") -> dict:
    from .bench import make
    from .imageio import write_png
    from .outputs import write_outputs
    from .plots import convergence_plot

    t0 = time.perf_counter()
    device = resolve_device(device)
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
    from .synthetic import evaluate

    start.update(evaluate(case, case.start_textures))
    table = markdown_table([start, *rows])
    print()
    print(table)
    metrics = [{k: v for k, v in r.items() if isinstance(v, (int, float, str)) or v is None} for r in [start, *rows]]
    written = write_outputs(out, renderer.scene, renderer, case.train, case.targets, results["multiphase"],
                            before_textures=case.start_textures, metrics=metrics,
                            title="warptex demo: plain vs multiphase on corrupted targets")
    convergence_plot({n: r.history for n, r in results.items()}, out / "convergence.png",
                     title="squared error against the corrupted targets (a robust run fits the boxes less)")
    print(f"\nreport: {written['report']}  ({time.perf_counter() - t0:.0f} s)")
    return {"rows": rows, "report": written["report"]}
