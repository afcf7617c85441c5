"""Many assets: a manifest of `warptex optimize` jobs run on one machine (one job per device at
a time) or as Ray tasks on a cluster (`pip install "warptex[ray]"`), each job isolated and
atomic, with --resume, progress across jobs and a summary (CSV, JSON, HTML index).

    import warptex.batch
    results = warptex.batch.run("jobs.jsonl", "out/")            # or ray="auto"
    [(r.name, r.status, r.error, r.figures.get("loss_end")) for r in results]
"""
from .api import run
from .job import JobResult
from .manifest import Job, load_manifest

__all__ = ["Job", "JobResult", "load_manifest", "run"]
