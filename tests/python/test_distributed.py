"""embed-dir on a real Dask cluster (meshmark.distributed): a scheduler and
two one-thread workers as separate processes; one worker is killed with
SIGKILL while it marks a model, and the batch still ends with the bytes of a
single-process run."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import PAYLOADS, ROUNDTRIP_MODELS

import distributed  # in requirements-dev.txt: a missing engine fails this suite, it is not skipped

BITS = PAYLOADS[ROUNDTRIP_MODELS[0]]
SEED = 5
# Small validation models (a second each), several copies of some, so that the
# run is still under way when the kill lands.
MODELS = {
    "a/spot.obj": "classic/alecjacobson/spot.obj",
    "a/homer.obj": "classic/alecjacobson/homer.obj",
    "b/fertility.off": "classic/libigl/fertility.off",
    "b/bunny.off": "classic/libigl/bunny.off",
    "c/spot2.obj": "classic/alecjacobson/spot.obj",
    "c/bunny2.off": "classic/libigl/bunny.off",
}
AGAIN = "b/fertility.off"  # removed after the run: the resume marks it alone
TIMEOUT = 300  # seconds for any one wait on this shared, loaded machine


def wait_for(what, condition, timeout=TIMEOUT, every=0.02):
    """Polls condition() until it returns a true value (returned), or fails."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(every)
    pytest.fail(f"timed out after {timeout} s waiting for {what}")


def dask_command(*args):
    """The `dask` command installed beside this Python (scheduler, worker)."""
    return [os.path.join(os.path.dirname(sys.executable), "dask"), *args]


class Cluster:
    """A scheduler and workers started as separate processes, ended by the fixture."""

    def __init__(self, root):
        self.root = root
        self.file = str(root / "scheduler.json")
        self.procs = {}
        self.logs = []

    def start(self, name, cmd):
        log = open(self.root / f"{name}.log", "wb")
        self.logs.append(log)
        self.procs[name] = subprocess.Popen(cmd, cwd=self.root, stdout=log, stderr=subprocess.STDOUT)

    def start_scheduler(self):
        self.start("scheduler", dask_command("scheduler", "--host", "127.0.0.1", "--port", "0",
                                             "--no-dashboard", "--scheduler-file", self.file))
        wait_for("the scheduler file", lambda: os.path.exists(self.file) and os.path.getsize(self.file) > 0)

    def start_worker(self, name):
        self.start(name, dask_command("worker", "--scheduler-file", self.file, "--name", name, "--nthreads", "1",
                                      "--no-nanny", "--memory-limit", "0",
                                      "--local-directory", str(self.root / name), "--no-dashboard"))

    def log(self, name):
        return (self.root / f"{name}.log").read_text(errors="replace")

    def stop(self):
        for p in self.procs.values():
            if p.poll() is None:
                p.terminate()
        for p in self.procs.values():
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for log in self.logs:
            log.close()


@pytest.fixture
def cluster(tmp_path):
    c = Cluster(tmp_path)
    try:
        c.start_scheduler()
        for name in ("w0", "w1"):
            c.start_worker(name)
        c.client = distributed.Client(scheduler_file=c.file, timeout=TIMEOUT)
        c.client.wait_for_workers(2, timeout=TIMEOUT)
        yield c
    finally:
        client = getattr(c, "client", None)
        if client is not None:
            client.close()
        c.stop()


@pytest.fixture
def models(corpus, tmp_path):
    src = tmp_path / "src"
    for rel, model in MODELS.items():
        (src / rel).parent.mkdir(parents=True, exist_ok=True)
        os.symlink(os.path.join(corpus, model), src / rel)
    return src


def finished_lines(folder):
    """Complete lines of the manifest the driver is appending to."""
    try:
        return (folder / "manifest.jsonl").read_text().count("\n")
    except FileNotFoundError:
        return 0


def manifest(folder):
    with open(folder / "manifest.jsonl") as fh:
        return [json.loads(line) for line in fh if line.strip()]


def without_times(entries):
    return [{k: v for k, v in e.items() if k != "seconds"} for e in entries]


def files(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def worker_address(client, name):
    return next(addr for addr, w in client.scheduler_info()["workers"].items() if w["name"] == name)


def worker_pid(client, name):
    """The process id of the worker named so, as the worker itself reports it."""
    addr = worker_address(client, name)
    return client.run(os.getpid, workers=[addr])[addr]


def busy_on(client, name):
    """The keys the scheduler has given this worker and not yet had back."""
    return client.processing().get(worker_address(client, name), [])


def test_dask_cluster_survives_a_killed_worker_with_single_process_bytes(mm, models, cluster, tmp_path):
    single = tmp_path / "single"
    r = mm.embed_dir(models, single, jobs=1, bits=BITS, seed=SEED, progress=False)
    assert (r.marked, r.failed) == (len(MODELS), 0)

    out = tmp_path / "dask"
    cmd = [sys.executable, "-m", "meshmark", "embed-dir", str(models), str(out), "--engine", "dask",
           "--scheduler", cluster.file, "--bits", BITS, "--seed", str(SEED), "--no-progress"]
    driver = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        pid = worker_pid(cluster.client, "w0")

        def mid_run():  # a model finished and w0 holds another
            assert driver.poll() is None, "the batch ended before w0 could be killed"
            return finished_lines(out) >= 1 and busy_on(cluster.client, "w0")

        held = wait_for("w0 to be marking a model after the first one finished", mid_run)
        os.kill(pid, signal.SIGKILL)
        cluster.procs["w0"].wait(timeout=TIMEOUT)
        stdout, stderr = driver.communicate(timeout=TIMEOUT)
    finally:
        if driver.poll() is None:
            driver.kill()
            driver.communicate()
    print(f"killed w0 (pid {pid}) while it held {held}")
    assert driver.returncode == 0, stderr + cluster.log("scheduler")
    assert f"{len(MODELS)} marked" in stdout
    wait_for("the scheduler to drop w0", lambda: len(cluster.client.scheduler_info()["workers"]) == 1)

    # one line per model, the same entries and the same files as the single-process run
    assert [e["path"] for e in manifest(out)] == sorted(MODELS)
    assert without_times(manifest(out)) == without_times(manifest(single))
    got, want = files(out), files(single)
    got.pop("manifest.jsonl"), want.pop("manifest.jsonl")
    assert sorted(got) == sorted(want)
    for rel in want:
        assert got[rel] == want[rel], f"{rel} differs from the single-process run"
    assert not [p for p in out.rglob("*") if ".tmp-meshmark-" in p.name]

    # resume on the cluster: only the model whose output is gone is marked again
    os.remove(out / AGAIN)
    again = mm.embed_dir(models, out, scheduler=cluster.file, bits=BITS, seed=SEED, progress=False)
    assert (again.marked, again.skipped, again.failed) == (1, len(MODELS) - 1, 0)
    assert (out / AGAIN).read_bytes() == want[AGAIN]
    by = {e["path"]: e for e in manifest(out)}
    assert by[AGAIN]["status"] == "marked"
    assert all(by[p]["status"] == "skipped" for p in MODELS if p != AGAIN)


class OtherWorkers:
    """A client whose one worker reports another meshmark (client.run's answer)."""

    def run(self, function, **kwargs):
        return {"tcp://10.0.0.9:40000": "0.0.0-other"}

    def map(self, *args, **kwargs):
        raise AssertionError("no task may be submitted to workers of another meshmark")


def test_dask_engine_refuses_workers_with_another_meshmark(mm, models, tmp_path):
    with pytest.raises(mm.InvalidInputError, match=r"tcp://10.0.0.9:40000 has meshmark 0.0.0-other"):
        mm.embed_dir(models, tmp_path / "out", client=OtherWorkers(), bits=BITS, seed=SEED, progress=False)
    assert not (tmp_path / "out" / "a" / "spot.obj").exists()


def test_engine_options_go_together(models, tmp_path):
    p = subprocess.run([sys.executable, "-m", "meshmark", "embed-dir", str(models), str(tmp_path / "o"), "--engine", "dask"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "--scheduler" in p.stderr


def test_dask_is_optional():
    """dask and distributed are an extra: meshmark and its local embed-dir never import them."""
    code = "import sys, meshmark, meshmark.batch, meshmark.distributed; print('distributed' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "False"
