"""`warptex batch`: manifests (JSON lines, CSV, a folder), per-job isolation (a bad input fails
its job only), atomic job folders with a marker, --resume after a kill, the summary, the same
outputs locally, with one worker process per device and through a local Ray instance, and the
per-GPU placement of Ray tasks on fake GPUs. Jobs are tiny: 2 views of 32 px, 4 steps."""
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import warptex.batch as batch
from warptex.batch import load_manifest
from warptex.batch.job import MARKER, PARTIAL_PREFIX, UnexpectedJobError
from warptex.cli import main
from warptex.errors import WarptexError

STEPS = 4


@pytest.fixture(scope="module")
def views(tmp_path_factory):
    """The default asset rendered from 2 views of 32 px: the targets of every job."""
    folder = tmp_path_factory.mktemp("batch") / "views"
    assert main(["render", "default", "--views", "2", "--resolution", "32", "--device", "cpu",
                 "--out", str(folder)]) == 0
    return folder / "transforms.json"


def four_jobs(views, folder: Path) -> Path:
    """A manifest of 3 good jobs (multiphase, plain, uncertainty) and one whose cameras file is missing."""
    rows = [{"name": "a", "asset": "default", "cameras": str(views), "steps": STEPS},
            {"name": "b", "asset": "default", "cameras": str(views), "steps": STEPS, "preset": "plain", "seed": 3},
            {"name": "bad", "asset": "default", "cameras": "nowhere/transforms.json", "steps": STEPS},
            {"name": "c", "asset": "default", "cameras": str(views), "steps": STEPS, "preset": "uncertainty",
             "maps": ["base_color"]}]
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "jobs.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return path


def by_name(results):
    return {r.name: r for r in results}


def assert_four_jobs(results, out: Path):
    r = by_name(results)
    assert [x.name for x in results] == ["a", "b", "bad", "c"]
    assert {n: x.status for n, x in r.items()} == {"a": "done", "b": "done", "bad": "failed", "c": "done"}
    # The bad job's error is one line naming the file; nothing of it is written.
    assert "\n" not in r["bad"].error and "nowhere/transforms.json" in r["bad"].error
    assert not (out / "bad").exists()
    for name in "abc":
        marker = json.loads((out / name / MARKER).read_text())
        assert marker["status"] == "done" and marker["spec"]["options"]["steps"] == STEPS
        assert (out / name / "report.html").exists() and (out / name / "optimized.glb").exists()
        assert r[name].figures["steps"] == STEPS and r[name].figures["loss_end"] > 0
        # the optimize job's own RunFolder committed inside the partial folder before the rename:
        # its manifest is complete, no staging folder is left, the report names the job's folder
        run = json.loads((out / name / ".warptex-run.json").read_text())
        assert run["complete"] and run["command"] == "optimize" and "report.html" in run["files"]
        assert not [p for p in (out / name).iterdir() if p.name.startswith(".warptex-staging")]
        assert f"--out {out / name}" in (out / name / "report.html").read_text()
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no partial folder, no lock


def same_outputs(out1: Path, out2: Path, names="abc"):
    """Bit-identical maps and GLBs and the same history (less its wall-clock seconds)."""
    for name in names:
        files1 = sorted(p.relative_to(out1 / name) for p in (out1 / name).rglob("*") if p.is_file())
        files2 = sorted(p.relative_to(out2 / name) for p in (out2 / name).rglob("*") if p.is_file())
        assert files1 == files2
        for rel in files1:
            if rel.suffix == ".exr" or rel.name == "optimized.glb":
                assert (out1 / name / rel).read_bytes() == (out2 / name / rel).read_bytes(), rel
        h1, h2 = (json.loads((o / name / "history.json").read_text()) for o in (out1, out2))
        h1.pop("seconds"), h2.pop("seconds")
        assert h1 == h2


@pytest.fixture(scope="module")
def local_run(views, tmp_path_factory):
    """The four jobs run locally, one after another in this process."""
    folder = tmp_path_factory.mktemp("local")
    manifest = four_jobs(views, folder)
    out = folder / "out"
    results = batch.run(manifest, out, device="cpu", progress=False)
    return manifest, out, results


# ---------------------------------------------------------------------------------- manifests


def test_manifest_formats_and_per_line_errors(tmp_path):
    (tmp_path / "jobs.jsonl").write_text(
        '# a comment\n'
        '{"asset": "chair.glb", "cameras": "chair/transforms.json", "steps": 50, "fill-unseen": true}\n'
        '\n'
        'not json\n'
        '{"asset": "default", "cameras": "v.json", "stepz": 3}\n'
        '{"name": "chair", "asset": "other.glb", "cameras": "v.json"}\n'
        '{"name": "../up", "asset": "default", "cameras": "v.json"}\n'
        '{"cameras": "v.json"}\n')
    jobs = load_manifest(tmp_path / "jobs.jsonl")
    assert [j.name for j in jobs] == ["chair", "job002", "job003", "chair", "../up", "job006"]
    first = jobs[0]
    assert first.error is None and first.options == {"steps": 50, "fill_unseen": True}
    assert first.asset == str(tmp_path / "chair.glb") and first.cameras == str(tmp_path / "chair" / "transforms.json")
    src = str(tmp_path / "jobs.jsonl")
    assert jobs[1].error.startswith(f"{src}:4: not valid JSON")
    assert jobs[2].error.startswith(f"{src}:5: unknown option(s) stepz")
    assert jobs[3].error == f"{src}:6: job name 'chair' is already used by {src}:2"
    assert "cannot be a folder name" in jobs[4].error
    assert jobs[5].error == f"{src}:8: missing 'asset' (a path)"

    (tmp_path / "jobs.csv").write_text("name,asset,cameras,steps,preset,fill_unseen\n"
                                       "x,default,v.json,7,plain,\n"
                                       "y,default,v.json,,,true\n")
    x, y = load_manifest(tmp_path / "jobs.csv")
    assert (x.name, x.options, x.error) == ("x", {"steps": "7", "preset": "plain"}, None)
    assert (y.name, y.options) == ("y", {"fill_unseen": "true"})

    for name in ("tree", "rock"):
        (tmp_path / "farm" / name / "views").mkdir(parents=True)
        (tmp_path / "farm" / name / "asset.glb").write_bytes(b"")
        (tmp_path / "farm" / name / "views" / "transforms.json").write_text("{}")
    (tmp_path / "farm" / "rock" / "options.json").write_text('{"steps": 9}')
    rock, tree = load_manifest(tmp_path / "farm")
    assert (rock.name, rock.options, tree.name, tree.options) == ("rock", {"steps": 9}, "tree", {})
    assert rock.asset == str(tmp_path / "farm" / "rock" / "asset.glb")


def test_unreadable_manifests_are_one_line_errors(tmp_path, capsys):
    assert main(["batch", str(tmp_path / "none.jsonl"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"warptex: error: {tmp_path / 'none.jsonl'}: manifest not found"]
    (tmp_path / "j.csv").write_text("a,b\n1,2\n")
    assert main(["batch", str(tmp_path / "j.csv"), "--out", str(tmp_path / "out")]) == 2
    assert "must name its columns" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
    # A batch whose jobs fail runs to its end and exits 1, each job's error on its own line.
    (tmp_path / "j.jsonl").write_text('{"name": "x", "asset": "default", "cameras": "no.json"}\n')
    assert main(["batch", str(tmp_path / "j.jsonl"), "--out", str(tmp_path / "out"), "--device", "cpu",
                 "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == f"warptex: job x failed: {tmp_path / 'no.json'}: cannot read camera file: No such file or directory"
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["counts"]["failed"] == 1


def test_ray_missing_is_one_line_and_writes_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    (tmp_path / "j.jsonl").write_text('{"name": "x", "asset": "default", "cameras": "no.json"}\n')
    assert main(["batch", str(tmp_path / "j.jsonl"), "--out", str(tmp_path / "out"), "--ray", "auto"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == \
        ['warptex: error: --ray needs Ray: pip install "warptex[ray]"']
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------------- local


def test_local_batch_isolates_the_bad_job_and_writes_the_summary(local_run):
    manifest, out, results = local_run
    assert_four_jobs(results, out)
    with open(out / "summary.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert [(row["name"], row["status"]) for row in table] == [("a", "done"), ("b", "done"), ("bad", "failed"),
                                                               ("c", "done")]
    assert table[0]["report"] == "a/report.html" and table[2]["report"] == ""
    assert "nowhere/transforms.json" in table[2]["error"] and float(table[1]["loss_end"]) > 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["counts"] == {"jobs": 4, "done": 3, "skipped": 0, "failed": 1, "pending": 0}
    assert summary["jobs_per_minute"] > 0
    index = (out / "index.html").read_text()
    assert index.count('href="') == 3 and '<a href="a/report.html">a</a>' in index
    umask = os.umask(0)
    os.umask(umask)
    for path, mode in ((out / "summary.csv", 0o666), (out / "a" / MARKER, 0o666), (out / "a", 0o777)):
        assert path.stat().st_mode & 0o777 == mode & ~umask, path


def test_retries_after_unexpected_errors(views, tmp_path, monkeypatch):
    from warptex.batch import local

    calls = []
    real = local.run_job

    def flaky(job, out_root, device, gpu_ids=()):
        calls.append(job.name)
        if job.name == "always" or calls.count(job.name) == 1:
            raise UnexpectedJobError("RuntimeError: lost the device")
        return real(job, out_root, device)

    monkeypatch.setattr(local, "run_job", flaky)
    jobs = [{"name": "once", "asset": "default", "cameras": str(views), "steps": 2},
            {"name": "always", "asset": "default", "cameras": str(views), "steps": 2}]
    once, always = batch.run(jobs, tmp_path / "out", device="cpu", max_retries=2, progress=False)
    assert (once.status, once.attempts) == ("done", 2)
    assert (always.status, always.attempts, always.error) == ("failed", 3, "RuntimeError: lost the device")
    assert calls == ["once", "once", "always", "always", "always"]


def test_one_worker_process_per_device_gives_the_same_outputs(local_run, tmp_path):
    manifest, local_out, _ = local_run
    two = tmp_path / "two.jsonl"  # jobs a and b: one per worker process
    two.write_text("".join(manifest.read_text().splitlines(keepends=True)[:2]))
    results = batch.run(two, tmp_path / "out", device="cpu,cpu", progress=False)
    assert [(r.name, r.status, r.attempts) for r in results] == [("a", "done", 1), ("b", "done", 1)]
    same_outputs(local_out, tmp_path / "out", names="ab")


def test_killed_batch_resumes(views, tmp_path, capsys):
    rows = [{"name": n, "asset": "default", "cameras": str(views), "steps": 12} for n in "pqrs"]
    manifest = tmp_path / "jobs.jsonl"
    manifest.write_text("".join(json.dumps(r) + "\n" for r in rows))
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "warptex", "batch", str(manifest), "--out", str(out),
                             "--device", "cpu", "--quiet"], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while not (out / "p" / MARKER).exists():
            assert proc.poll() is None and time.monotonic() < deadline, "the batch ended before its first job"
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the batch and any process it started
        proc.wait()
    # Killed partway: complete job folders only, each with its marker.
    finished = sorted(p.name for p in out.iterdir() if not p.name.startswith(".") and p.is_dir())
    assert "p" in finished and len(finished) < 4
    assert all((out / n / MARKER).exists() for n in finished)
    stamps = {n: (out / n / MARKER).stat().st_mtime_ns for n in finished}

    # Without --resume the folder is refused, and nothing is touched.
    assert main(["batch", str(manifest), "--out", str(out), "--device", "cpu", "--quiet"]) == 2
    assert "use --resume" in capsys.readouterr().err

    rows[3]["steps"] = 13  # a changed job is redone even if it was complete
    manifest.write_text("".join(json.dumps(r) + "\n" for r in rows))
    # A batch killed while rewriting its summary leaves the atomic write's temporary (the kill
    # above lands there now and then); the resumed batch removes it.
    (out / ".index.html.4242.0.tmp").write_text("<html")
    results = batch.run(manifest, out, device="cpu", resume=True, progress=False)
    status = {r.name: r.status for r in results}
    assert status == {n: ("skipped" if n in finished and n != "s" else "done") for n in "pqrs"}
    assert {n: (out / n / MARKER).stat().st_mtime_ns for n in finished if n != "s"} == \
           {n: t for n, t in stamps.items() if n != "s"}
    assert json.loads((out / "s" / MARKER).read_text())["spec"]["options"]["steps"] == 13
    assert not [p for p in out.iterdir() if p.name.startswith(".")]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["counts"]["failed"] == 0 and summary["counts"]["pending"] == 0


def test_stale_summary_temporaries_go_and_other_dot_files_stay(tmp_path):
    from warptex.batch.summary import remove_stale_temporaries

    stale = [".summary.csv.17.0.tmp", ".summary.json.17.3.tmp", ".index.html.99999.12.tmp"]
    kept = [".notes.tmp", ".index.html.bak", ".summary.json.x.0.tmp", "summary.json", ".report.html.17.0.tmp"]
    for name in stale + kept:
        (tmp_path / name).write_text("x")
    (tmp_path / ".index.html.5.0.tmp.d").mkdir()
    remove_stale_temporaries(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(kept + [".index.html.5.0.tmp.d"])


def test_resume_never_overwrites_what_warptex_did_not_write(views, tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    manifest = tmp_path / "jobs.jsonl"
    manifest.write_text(json.dumps({"name": "notes", "asset": "default", "cameras": str(views), "steps": 2}) + "\n")
    assert main(["batch", str(manifest), "--out", str(mine), "--resume", "--device", "cpu", "--quiet"]) == 2
    assert "not a warptex batch folder" in capsys.readouterr().err
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]

    out = tmp_path / "out"
    assert main(["batch", str(manifest), "--out", str(out), "--device", "cpu", "--quiet"]) == 0
    (out / "notes" / MARKER).unlink()  # now the folder is no longer a job warptex completed
    (out / "notes" / "extra.txt").write_text("keep")
    (result,) = batch.run(manifest, out, device="cpu", resume=True, progress=False)
    assert result.status == "failed" and "was not written by warptex batch" in result.error
    assert (out / "notes" / "extra.txt").read_text() == "keep"


# ---------------------------------------------------------------------------------- Ray


@pytest.fixture(scope="module")
def ray_cluster():
    """A local Ray instance with 2 CPUs and 2 fake GPUs (declared, not present): Ray places GPU
    tasks on them and sets CUDA_VISIBLE_DEVICES while the jobs run on Warp's CPU backend."""
    if os.environ.get("CI"):  # .ci/run installs the ray extra: there these tests must run
        import ray
    else:
        ray = pytest.importorskip("ray")
    ray.init(address="local", num_cpus=2, num_gpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_ray_runs_the_manifest_like_the_local_batch(ray_cluster, local_run, tmp_path):
    manifest, local_out, _ = local_run
    out = tmp_path / "out"
    results = batch.run(manifest, out, ray="auto", gpus_per_job=1, device="cpu", progress=False)
    assert_four_jobs(results, out)
    same_outputs(local_out, out)
    assert ray_cluster.is_initialized()  # the batch leaves a Ray it did not start running
    # Per-GPU placement: each task held one of the 2 GPUs; tasks that overlapped in time held different ones.
    ran = [r for r in results if r.started]
    assert all(len(r.gpu_ids) == 1 and r.gpu_ids[0] in ("0", "1") for r in ran)
    for i, r in enumerate(ran):
        for s in ran[i + 1:]:
            if r.started < s.finished and s.started < r.finished:
                assert r.gpu_ids != s.gpu_ids, (r, s)
    assert {r.gpu_ids[0] for r in ran} == {"0", "1"}  # 2 slots, and Ray used both


def test_ray_gives_a_two_gpu_job_both_gpus_and_runs_such_jobs_one_at_a_time(ray_cluster, tmp_path):
    jobs = [{"name": f"j{i}", "asset": "default", "cameras": str(tmp_path / "absent.json")} for i in range(2)]
    results = batch.run(jobs, tmp_path / "out", ray="auto", gpus_per_job=2, device="cpu", progress=False)
    assert [r.status for r in results] == ["failed", "failed"]  # fast: no cameras file
    assert all(sorted(r.gpu_ids) == ["0", "1"] for r in results)
    first, second = sorted(results, key=lambda r: r.started)
    assert second.started >= first.finished
    with pytest.raises(WarptexError, match="the Ray cluster has 2 GPU"):
        batch.run(jobs, tmp_path / "out3", ray="auto", gpus_per_job=3, device="cpu", progress=False)
    assert not (tmp_path / "out3").exists()


def _dying_task(job, out_root, device):
    """A Ray task body whose worker process dies: on every attempt of job 'always', on the first
    of any other job (attempts are counted in a file beside the batch folder)."""
    import os
    from pathlib import Path

    from warptex.batch.ray_runner import _job_task

    count = Path(out_root).parent / f"{job.name}.attempts"
    with open(count, "a") as f:
        f.write("x")
    if job.name == "always" or count.read_text() == "x":
        os._exit(1)
    return _job_task(job, out_root, device)


def test_ray_retries_a_task_whose_worker_died(ray_cluster, views, tmp_path, monkeypatch):
    from ray import cloudpickle

    from warptex.batch import ray_runner

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this test file
    monkeypatch.setattr(ray_runner, "_job_task", _dying_task)
    jobs = [{"name": n, "asset": "default", "cameras": str(views), "steps": 2} for n in ("once", "always")]
    once, always = batch.run(jobs, tmp_path / "out", ray="auto", gpus_per_job=0, max_retries=1, device="cpu",
                             progress=False)
    assert once.status == "done" and (tmp_path / "once.attempts").read_text() == "xx"
    assert always.status == "failed" and (tmp_path / "always.attempts").read_text() == "xx"
    assert "\n" not in always.error and "died" in always.error.lower(), always.error
    assert always.error.endswith("(ran 2 times)") and always.attempts == 2
    assert not (tmp_path / "out" / "always").exists()
