"""embed-dir on a Dask cluster: ``meshmark embed-dir SRC DST --engine dask
--scheduler ADDRESS`` and :func:`embed_dir` with ``client=`` or ``scheduler=``.

Dask distributed does the scheduling: one task per model, submitted in path
order; a worker that dies takes its tasks with it and the scheduler runs them
again on another worker (up to its ``distributed.scheduler.allowed-failures``,
after which the model is reported ``failed``); the dashboard shows the tasks
(``meshmark-embed``) and the driver shows the usual progress bar.

The division of work is the one of the local engine (meshmark.batch): each
worker marks a model and writes its output and record itself, atomically and
record first (meshmark's output writer), so a worker killed mid-model leaves
neither or the record alone, and the task run again writes the same bytes;
the driver alone writes the manifest. The folders must therefore be paths
that every worker sees under the same name (a shared file system), and every
worker must run the same meshmark as the driver (checked before the run).

Requires the ``dask`` extra (``pip install meshmark[dask]``).
"""

from __future__ import annotations

import uuid
from typing import Any, Callable, Dict, List, Optional

from ._errors import InvalidInputError

__all__ = ["embed_dir", "connect", "run_tasks"]

TASK_PREFIX = "meshmark-embed"


def _distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise InvalidInputError(
            "the Dask engine needs the packages dask and distributed (pip install meshmark[dask])"
        ) from None
    return distributed


def connect(scheduler: str, timeout: float = 30.0) -> Any:
    """A distributed.Client connected to the scheduler at this address
    (tcp://host:port, or a scheduler file's path)."""
    distributed = _distributed()
    if not isinstance(scheduler, str) or not scheduler:
        raise InvalidInputError(f"scheduler must be an address such as tcp://host:8786, got {scheduler!r}")
    try:
        if scheduler.endswith(".json"):
            return distributed.Client(scheduler_file=scheduler, timeout=timeout)
        return distributed.Client(scheduler, timeout=timeout)
    except OSError as e:
        raise OSError(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None


def _worker_version() -> str:
    """The meshmark a worker imports (runs on each worker)."""
    import meshmark

    return meshmark.__version__


def check_workers(client: Any) -> None:
    """Refuses a cluster whose workers run another meshmark than the driver's,
    or cannot import it: their marks would not be the bytes this build makes.
    (Workers that join later are not checked.)"""
    import meshmark

    try:
        versions = client.run(_worker_version, on_error="return")
    except TypeError:  # older distributed: no on_error
        versions = client.run(_worker_version)
    wrong = {w: v for w, v in versions.items() if v != meshmark.__version__}
    if wrong:
        worker, found = sorted(wrong.items())[0]
        why = f"meshmark {found}" if isinstance(found, str) else f"no usable meshmark ({type(found).__name__}: {found})"
        raise InvalidInputError(
            f"Dask worker {worker} has {why}; this driver runs meshmark {meshmark.__version__}"
        )


def _lost(task: Dict[str, Any], error: BaseException) -> Dict[str, Any]:
    """The manifest entry of a model whose task did not come back."""
    from .batch import _crashed

    entry = _crashed(task)
    if type(error).__name__ == "KilledWorker":
        entry["reason"] = "every Dask worker that ran this model died (distributed.scheduler.allowed-failures)"
    else:
        entry["reason"] = f"the Dask task failed: {type(error).__name__}: {error}"
    return entry


def run_tasks(tasks: List[Dict[str, Any]], client: Any, on_done: Callable[[Dict[str, Any]], None]) -> None:
    """Runs meshmark.batch's tasks on the cluster, calling on_done(entry) in
    the driver as each model finishes. On Ctrl-C (or any other exception) the
    models already finished are reported and the rest are cancelled."""
    distributed = _distributed()
    from .batch import _mark_one

    check_workers(client)
    run = uuid.uuid4().hex[:8]
    keys = [f"{TASK_PREFIX}-{run}-{i:06d}" for i in range(len(tasks))]
    futures = client.map(_mark_one, tasks, key=keys, pure=False)
    task_of = dict(zip((f.key for f in futures), tasks))
    reported = set()
    try:
        for fut in distributed.as_completed(futures):
            reported.add(fut.key)
            on_done(_entry(fut, task_of[fut.key]))
    except BaseException:
        for fut in futures:  # finished while we were interrupted: still in the manifest
            if fut.key not in reported and fut.status == "finished":
                on_done(fut.result())
        client.cancel(futures)
        raise


def _entry(fut: Any, task: Dict[str, Any]) -> Dict[str, Any]:
    try:
        return fut.result()
    except Exception as e:  # a lost task; a bad model is an entry, never an exception
        return _lost(task, e)


def embed_dir(src: Any, dst: Any, *, client: Any = None, scheduler: Optional[str] = None, **options: Any) -> Any:
    """meshmark.embed_dir on a Dask cluster: give a distributed.Client or a
    scheduler address. Same options, manifest, resume and records as the
    local engine."""
    from .batch import embed_dir as _embed_dir

    if (client is None) == (scheduler is None):
        raise InvalidInputError("give a Dask client or a scheduler address (one of them)")
    return _embed_dir(src, dst, client=client, scheduler=scheduler, **options)
