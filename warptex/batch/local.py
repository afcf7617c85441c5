"""The batch on one machine: one job per device at a time. With one device (a CPU machine, or
one GPU) the jobs run one after another in this process; with several, each device gets one
worker process of its own, which keeps its Warp modules loaded from job to job."""
from __future__ import annotations

import concurrent.futures as futures
import multiprocessing

from .job import UnexpectedJobError, failed_result, run_job


def default_devices() -> list[str]:
    """Every CUDA device Warp sees, else the CPU."""
    import warp as wp

    wp.init()
    cuda = [str(d) for d in wp.get_cuda_devices()]
    return cuda or ["cpu"]


def run_local(todo, out_root, devices, max_retries, started, ended) -> None:
    """Run the (index, Job) pairs of `todo`; calls started(index, device) and ended(index, result).

    A job that raises UnexpectedJobError, or whose worker process dies, is run again up to
    `max_retries` times before it counts as failed.
    """
    if len(devices) == 1:
        _in_process(todo, out_root, devices[0], max_retries, started, ended)
    else:
        _worker_pools(todo, out_root, devices, max_retries, started, ended)


def _in_process(todo, out_root, device, max_retries, started, ended) -> None:
    for index, job in todo:
        started(index, device)
        for attempt in range(1, max_retries + 2):
            try:
                result = run_job(job, out_root, device)
            except UnexpectedJobError as exc:
                if attempt <= max_retries:
                    continue
                result = failed_result(job, str(exc), device, attempt, exc)
            result.attempts = attempt
            break
        ended(index, result)


def _worker_pools(todo, out_root, devices, max_retries, started, ended) -> None:
    context = multiprocessing.get_context("spawn")  # a fresh interpreter: no forked Warp/CUDA state
    pools = {d: None for d in range(len(devices))}
    queue = [(index, job, 1) for index, job in todo]
    running = {}  # future -> (index, job, attempt, slot)

    def pool(slot):
        if pools[slot] is None:
            pools[slot] = futures.ProcessPoolExecutor(max_workers=1, mp_context=context)
        return pools[slot]

    try:
        while queue or running:
            busy = {slot for *_, slot in running.values()}
            for slot in range(len(devices)):
                if slot in busy or not queue:
                    continue
                index, job, attempt = queue.pop(0)
                if attempt == 1:
                    started(index, devices[slot])
                future = pool(slot).submit(run_job, job, str(out_root), devices[slot])
                running[future] = (index, job, attempt, slot)
            finished, _ = futures.wait(list(running), return_when=futures.FIRST_COMPLETED)
            for future in finished:
                index, job, attempt, slot = running.pop(future)
                try:
                    result = future.result()
                except KeyboardInterrupt:
                    raise
                except (UnexpectedJobError, futures.process.BrokenProcessPool) as exc:
                    if isinstance(exc, futures.process.BrokenProcessPool):
                        pools[slot].shutdown(wait=False, cancel_futures=True)
                        pools[slot] = None  # the worker died (killed, out of memory): a new one
                        problem = f"the worker process on {devices[slot]} died"
                    else:
                        problem = str(exc)
                    if attempt <= max_retries:
                        queue.insert(0, (index, job, attempt + 1))
                        continue
                    result = failed_result(job, problem, devices[slot], attempt, exc)
                result.attempts = attempt
                ended(index, result)
    finally:
        for p in pools.values():
            if p is not None:
                p.shutdown(wait=True, cancel_futures=True)
