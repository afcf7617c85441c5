"""The batch on a Ray cluster: each job is one Ray task that asks for `gpus_per_job` GPUs;
Ray places the tasks, results are gathered as they finish, and a task whose worker died or that
raised an unexpected error is retried by Ray up to `max_retries` times. Ray is optional
(`pip install "warptex[ray]"`)."""
from __future__ import annotations

from ..errors import WarptexError
from .job import UnexpectedJobError, failed_result, run_job


def _job_task(job, out_root, device):
    """The body of one Ray task: the job on the GPU Ray gave this worker (CUDA_VISIBLE_DEVICES
    holds only it, so it is cuda:0), or on the CPU when the task asked for none."""
    import ray

    gpu_ids = [str(g) for g in ray.get_gpu_ids()]
    if device is None:
        device = "cuda:0" if gpu_ids else "cpu"
    return run_job(job, out_root, device, gpu_ids)


def import_ray():
    try:
        import ray
    except ImportError:
        raise WarptexError('--ray needs Ray: pip install "warptex[ray]"') from None
    return ray


def connect(address: str | None):
    """ray.init for --ray: 'auto' joins the cluster this machine is part of (RAY_ADDRESS or a
    running `ray start`) and otherwise starts Ray on this machine; anything else is the address
    of a cluster. Returns (ray, whether this call started the connection)."""
    ray = import_ray()
    if ray.is_initialized():
        return ray, False
    try:
        ray.init(address=None if address in (None, "auto") else address, include_dashboard=False,
                 log_to_driver=False)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        raise WarptexError(f"--ray {address}: cannot connect to Ray: {str(exc).splitlines()[0]}") from None
    return ray, True


def slots(ray, gpus_per_job: float) -> int:
    """How many jobs the cluster runs at once (for the progress lines and the ETA)."""
    resources = ray.cluster_resources()
    by_cpu = int(resources.get("CPU", 1))
    if gpus_per_job > 0:
        return max(1, min(int(resources.get("GPU", 0) / gpus_per_job + 1e-9), by_cpu))
    return max(1, by_cpu)


def default_gpus_per_job(ray) -> float:
    """One GPU per job on a cluster with GPUs, none on a CPU cluster."""
    return 1.0 if ray.cluster_resources().get("GPU", 0) > 0 else 0.0


def check_gpus(ray, gpus_per_job: float) -> None:
    """Tasks asking for more GPUs than the cluster has would wait forever: refuse them now."""
    have = ray.cluster_resources().get("GPU", 0)
    if gpus_per_job > have:
        raise WarptexError(f"--gpus-per-job {gpus_per_job:g}: the Ray cluster has {have:g} GPU(s)")


def run_ray(ray, todo, out_root, gpus_per_job, max_retries, device, started, ended) -> None:
    """Submit every (index, Job) of `todo` as a task and gather the results as they finish."""
    task = ray.remote(_job_task).options(num_cpus=1, num_gpus=gpus_per_job, max_retries=max_retries,
                                         retry_exceptions=[UnexpectedJobError])
    pending = {task.remote(job, str(out_root), device): (index, job) for index, job in todo}
    # Ray does not tell the driver when a task starts: the progress counts the first `capacity`
    # not yet finished, in submission order, as running.
    order, shown = list(pending), set()

    def show_running():
        for ref in order:
            if sum(r in pending for r in shown) >= capacity:
                break
            if ref in pending and ref not in shown:
                shown.add(ref)
                started(pending[ref][0], "ray")

    capacity = slots(ray, gpus_per_job)
    show_running()
    try:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                if ref not in shown:
                    shown.add(ref)
                    started(pending[ref][0], "ray")
                index, job = pending.pop(ref)
                try:
                    result = ray.get(ref)
                except Exception as exc:  # RayTaskError after the retries, a lost node, ...
                    cause = getattr(exc, "cause", None) or exc
                    text = str(cause).strip().splitlines()
                    result = failed_result(job, f"{type(cause).__name__}: {text[-1] if text else ''} "
                                                f"(ran {max_retries + 1} times)", attempts=max_retries + 1, exc=exc)
                ended(index, result)
            show_running()
    except KeyboardInterrupt:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
