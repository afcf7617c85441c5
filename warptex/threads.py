"""Independent pieces of host work (one per view, frame or map) run in threads.

numpy's array operations, skimage's filters, PNG coding and zlib release the GIL, so a pool of
threads spreads such work over the cores without copying the arrays into processes. At the
paper's 36 x 1024^2 views, done one after another, the host's share of a job (reading the
targets, the silhouette fits, judging and showing the result, the final maps) had grown longer
than the GPU's optimization.
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor


def in_threads(work, count: int) -> list:
    """[work(i) for i in range(count)], in up to one thread per core. The results come in order,
    and an exception is raised as the first failing i's would be (later ones may still run)."""
    workers = min(count, os.cpu_count() or 1)
    if workers <= 1:
        return [work(i) for i in range(count)]
    with ThreadPoolExecutor(workers) as pool:
        return list(pool.map(work, range(count)))
