"""Marking a folder tree of models: ``meshmark embed-dir SRC DST`` and
:func:`embed_dir`.

Each model SRC/P is marked in a worker process and written to DST/P (same
format, written atomically), its record to RECORD_DIR/P.record.json
(RECORD_DIR defaults to DST). A manifest (JSON lines, default
DST/manifest.jsonl) gets one line per model as soon as that model is done,
flushed to disk:

    {"path": P, "status": "marked" | "skipped" | "failed", "reason": ...,
     "bits": ..., "psnr": ..., "seconds": ..., ...}

A model that cannot be read or marked is reported (``failed`` and why) and
the batch goes on. A rerun skips every model whose manifest entry is
``marked`` (or ``skipped``) with the same settings, the same source file,
and output and record files that still match the hashes recorded; the rest
is (re)marked. When a run completes, the manifest is rewritten (atomically)
with exactly one line per model, in path order.

Engines: local worker processes (``jobs=N``, the default), or a Dask
cluster (``client=`` or ``scheduler=``; ``--engine dask --scheduler ADDRESS``;
meshmark.distributed), where Dask schedules one task per model and runs a
lost worker's models again. The tasks, manifest, resume and records are the
same with either. Once every model is done, temporary files that a worker
killed mid-write left beside the outputs are removed.

Seeds: with ``seed=S`` every model is marked with seed S, exactly as
``meshmark embed IN OUT --seed S`` would mark it (the same output bytes and
record). Without a seed the core picks one per model. Either way the seed
is stored in the model's record and in the manifest.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import contextlib
import hashlib
import json
import multiprocessing
import os
import signal
import sys
import time
import warnings
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Iterable, Iterator, List, Optional, Sequence

from ._errors import Error, FileError, InvalidInputError

__all__ = ["embed_dir", "BatchResult", "find_models", "read_manifest", "MANIFEST_NAME", "RECORD_SUFFIX"]

MANIFEST_NAME = "manifest.jsonl"
RECORD_SUFFIX = ".record.json"
_DONE = ("marked", "skipped")


@dataclass
class BatchResult:
    """What embed_dir did: counts, the manifest path, and this run's entries (path order)."""

    marked: int = 0
    skipped: int = 0
    failed: int = 0
    manifest: str = ""
    entries: List[Dict[str, Any]] = field(default_factory=list)

    @property
    def total(self) -> int:
        return self.marked + self.skipped + self.failed


# ------------------------------------------------------------------ helpers


def _sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _inside(path: str, folder: str) -> bool:
    path, folder = os.path.realpath(path), os.path.realpath(folder)
    return path == folder or path.startswith(folder + os.sep)


def find_models(src: str, exclude: Sequence[str] = ()) -> List[str]:
    """Relative paths ('/'-separated, sorted) of the model files under src that
    this build reads, leaving out hidden files and folders and the folders in
    exclude (e.g. the output folder when it lies inside src)."""
    from .io import handles

    out = []
    for root, dirs, files in os.walk(src):
        dirs[:] = sorted(
            d for d in dirs if not d.startswith(".") and not any(_inside(os.path.join(root, d), e) for e in exclude)
        )
        for name in sorted(files):
            if name.startswith(".") or name.endswith(RECORD_SUFFIX):
                continue
            if handles(name):
                out.append(os.path.relpath(os.path.join(root, name), src).replace(os.sep, "/"))
    return sorted(out)


def read_manifest(path: str) -> Dict[str, Dict[str, Any]]:
    """The last entry of each path in a manifest (lines that do not parse,
    such as a line cut short by a crash, are ignored)."""
    entries: Dict[str, Dict[str, Any]] = {}
    if not os.path.exists(path):
        return entries
    with open(path, "r", encoding="utf-8", errors="replace") as fh:
        for line in fh:
            line = line.strip()
            if not line:
                continue
            try:
                e = json.loads(line)
            except ValueError:
                continue
            if isinstance(e, dict) and isinstance(e.get("path"), str):
                entries[e["path"]] = e
    return entries


class _Manifest:
    """Appends one JSON line per finished model, flushed and synced at once."""

    def __init__(self, path: str) -> None:
        self.path = path
        d = os.path.dirname(os.path.abspath(path))
        os.makedirs(d, exist_ok=True)
        self.fh = open(path, "a+b")
        # a line cut short by an earlier crash must not swallow the next one
        self.fh.seek(0, os.SEEK_END)
        if self.fh.tell() > 0:
            self.fh.seek(-1, os.SEEK_END)
            if self.fh.read(1) != b"\n":
                self.fh.write(b"\n")
        self.fh.seek(0, os.SEEK_END)

    def append(self, entry: Dict[str, Any]) -> None:
        self.fh.write((json.dumps(entry, sort_keys=True) + "\n").encode("utf-8"))
        self.fh.flush()
        os.fsync(self.fh.fileno())

    def close(self) -> None:
        self.fh.close()

    def rewrite(self, entries: Iterable[Dict[str, Any]]) -> None:
        """Replaces the manifest by these entries, through the core's output
        writer (an exclusive temporary file, synced, renamed into place)."""
        from . import _core

        data = b"".join((json.dumps(e, sort_keys=True) + "\n").encode("utf-8") for e in entries)
        _core.write_file_atomic(self.path, data)


# ------------------------------------------------------------------ the worker


def _mark_one(task: Dict[str, Any]) -> Dict[str, Any]:
    """Marks one model (runs in a worker process). Never raises for a bad model."""
    from . import _api
    from .io import _save_with_record, load

    t0 = time.perf_counter()
    entry: Dict[str, Any] = {
        "path": task["rel"],
        "output": task["out_rel"],
        "record": task["record_rel"],
        "settings": task["settings"],
    }
    try:
        entry["source_sha256"] = _sha256(task["src"])
        for d in {os.path.dirname(task["out"]), os.path.dirname(task["record_path"])}:
            os.makedirs(d, exist_ok=True)
        if task["src"].lower().endswith((".glb", ".gltf")):
            entry.update(_mark_asset(task))
            entry["seconds"] = round(time.perf_counter() - t0, 4)
            return entry
        mesh = load(task["src"])
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            marked, record = _api.embed(
                mesh.vertices, mesh.faces, bits=task["bits"], seed=task["seed"], nbits=task["nbits"],
                target_psnr=task.get("target_psnr"), **task["params"]
            )
        _save_with_record(task["out"], marked, mesh, record, task["record_path"])
        entry.update(
            status="marked",
            reason="",
            bits=record.bits,
            seed=record.seed,
            psnr=record.psnr,
            h=record.params.h,
            vertices=int(len(mesh.vertices)),
            output_sha256=_sha256(task["out"]),
            record_sha256=_sha256(task["record_path"]),
            warnings=[str(w.message) for w in caught],
        )
    except Error as e:
        entry.update(status="failed", reason=f"{e.status}: {e}")
    except MemoryError:
        entry.update(status="failed", reason="out of memory")
    except Exception as e:  # a bad model never stops the batch
        entry.update(status="failed", reason=f"{type(e).__name__}: {e}")
    entry["seconds"] = round(time.perf_counter() - t0, 4)
    return entry


def _mark_asset(task: Dict[str, Any]) -> Dict[str, Any]:
    """A glTF asset: every usable mesh marked, one asset record (meshmark.gltf)."""
    from . import gltf

    r = gltf.embed_file(
        task["src"], task["out"], bits=task["bits"], seed=task["seed"], nbits=task["nbits"],
        record=task["record_path"], target_psnr=task.get("target_psnr"), overwrite=True, **task["params"],
    )
    marked = [m for m in r["meshes"] if m["marked"]]
    rec = json.loads(r["record_json"])
    return {
        "status": "marked",
        "reason": "",
        "bits": _asset_bits(rec),
        "seed": task["seed"],
        "psnr": min(m["psnr"] for m in marked) if marked else None,
        "vertices": int(sum(m["welded_vertices"] for m in r["meshes"])),
        "meshes": [{k: m[k] for k in ("mesh", "name", "marked", "reason", "psnr")} for m in r["meshes"]],
        "output_sha256": _sha256(task["out"]),
        "record_sha256": _sha256(task["record_path"]),
        "warnings": [],
    }


def _asset_bits(rec: Any) -> Optional[str]:
    """The payload of an asset record (the same for every entry)."""
    if isinstance(rec, dict):
        for key in ("bits", "payload"):
            if isinstance(rec.get(key), str):
                return rec[key]
        for e in rec.get("entries") or rec.get("meshes") or []:
            inner = e.get("record", e) if isinstance(e, dict) else None
            if isinstance(inner, dict) and isinstance(inner.get("bits"), str):
                return inner["bits"]
    return None


def _crashed(task: Dict[str, Any]) -> Dict[str, Any]:
    return {
        "path": task["rel"],
        "output": task["out_rel"],
        "record": task["record_rel"],
        "settings": task["settings"],
        "status": "failed",
        "reason": "the worker process died while marking this model",
        "seconds": 0.0,
    }


def _worker_signals() -> None:
    """Worker initializer: Ctrl-C goes to the parent, which ends the workers
    with SIGTERM; that removes a worker's files in flight first."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from . import _core

    _core.remove_outputs_on_sigterm()


def _stop_workers(ex: cf.ProcessPoolExecutor) -> None:
    """Ends every worker at once. A worker's write publishes the record before
    the output (meshmark's output writer), so a worker ended mid-model leaves
    neither, or the record alone, never an output without its record."""
    processes = list(getattr(ex, "_processes", {}).values())
    ex.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            p.terminate()
    for p in processes:
        p.join(timeout=5)


def _run(tasks: List[Dict[str, Any]], jobs: int, on_done: Callable[[Dict[str, Any]], None]) -> None:
    """Runs the tasks in worker processes. If a worker dies (a crash in native
    code takes its whole pool down), the unfinished tasks are retried one per
    fresh process, so only the model that kills its process is failed. On
    Ctrl-C (or any other exception) the models already finished are reported
    and the workers are ended at once."""
    ctx = multiprocessing.get_context("spawn")
    broken: List[Dict[str, Any]] = []
    ex = cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_worker_signals)
    futures = {ex.submit(_mark_one, t): t for t in tasks}
    reported = set()
    try:
        for fut in cf.as_completed(futures):
            reported.add(fut)
            try:
                on_done(fut.result())
            except BrokenProcessPool:
                broken.append(futures[fut])
    except BaseException:
        for fut in futures:  # finished while we were interrupted: still in the manifest
            if fut not in reported and fut.done() and not fut.cancelled() and fut.exception() is None:
                on_done(fut.result())
        _stop_workers(ex)
        raise
    ex.shutdown(wait=True)
    for t in broken:
        with cf.ProcessPoolExecutor(max_workers=1, mp_context=ctx, initializer=_worker_signals) as one:
            try:
                on_done(one.submit(_mark_one, t).result())
            except BrokenProcessPool:
                on_done(_crashed(t))


class _Progress:
    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.n = total, 0
        self.counts = {"marked": 0, "skipped": 0, "failed": 0}
        self.bar = None
        self.enabled = enabled
        if enabled:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, unit="model", desc="embed-dir", file=sys.stderr, dynamic_ncols=True)
            except ImportError:
                self.bar = None
        self.tty = sys.stderr.isatty()

    def message(self, text: str) -> None:
        if self.bar is not None:
            self.bar.write(text, file=sys.stderr)
        else:
            if self.enabled and self.tty:
                sys.stderr.write("\r\033[K")
            sys.stderr.write(text + "\n")
            sys.stderr.flush()

    def update(self, status: str) -> None:
        self.n += 1
        self.counts[status] = self.counts.get(status, 0) + 1
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.set_postfix(self.counts, refresh=False)
            self.bar.update(1)
        else:
            c = self.counts
            text = f"embed-dir: {self.n}/{self.total} (marked {c['marked']}, skipped {c['skipped']}, failed {c['failed']})"
            sys.stderr.write(("\r\033[K" + text) if self.tty else text + "\n")
            sys.stderr.flush()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.enabled and self.tty:
            sys.stderr.write("\n")
            sys.stderr.flush()


@contextlib.contextmanager
def _engine(jobs: Optional[int], client: Any, scheduler: Optional[str]) -> Iterator[Callable[..., None]]:
    """Yields run(tasks, on_done): local worker processes, or a Dask cluster
    (the client given, or one connected to the scheduler here, closed after)."""
    if client is None and scheduler is None:
        n = jobs or os.cpu_count() or 1
        yield lambda tasks, on_done: _run(tasks, min(n, len(tasks)), on_done)
        return
    from . import distributed

    own = distributed.connect(scheduler) if client is None else None
    try:
        yield lambda tasks, on_done: distributed.run_tasks(tasks, own or client, on_done)
    finally:
        if own is not None:
            own.close()


def _up_to_date(prev: Optional[Dict[str, Any]], task: Dict[str, Any]) -> bool:
    if not prev or prev.get("status") not in _DONE or prev.get("settings") != task["settings"]:
        return False
    if prev.get("output") != task["out_rel"] or prev.get("record") != task["record_rel"]:
        return False
    try:
        return (
            prev.get("output_sha256") == _sha256(task["out"])
            and prev.get("record_sha256") == _sha256(task["record_path"])
            and prev.get("source_sha256") == _sha256(task["src"])
        )
    except OSError:  # output or record missing or unreadable: mark again
        return False


def _remove_temporaries(tasks: List[Dict[str, Any]]) -> None:
    """Removes what a worker killed mid-write (SIGKILL, a lost cluster node)
    left beside the outputs and records: meshmark's writer stages each file
    as TARGET.tmp-meshmark-XXXX. Called once every model is done, when no
    worker of this batch writes any more."""
    targets: Dict[str, set] = {}
    for t in tasks:
        for path in (t["out"], t["record_path"]):
            folder, name = os.path.split(path)
            targets.setdefault(folder, set()).add(name)
    for folder, names in targets.items():
        try:
            entries = os.listdir(folder)
        except OSError:
            continue
        for e in entries:
            target, sep, _ = e.partition(".tmp-meshmark-")
            if sep and target in names:
                with contextlib.suppress(OSError):
                    os.remove(os.path.join(folder, e))


# ------------------------------------------------------------------ the API


def embed_dir(
    src: Any,
    dst: Any,
    *,
    record_dir: Any = None,
    manifest: Any = None,
    jobs: Optional[int] = None,
    bits: Any = None,
    nbits: Optional[int] = None,
    seed: Optional[int] = None,
    progress: bool = True,
    target_psnr: Optional[float] = None,
    client: Any = None,
    scheduler: Optional[str] = None,
    **params: Any,
) -> BatchResult:
    """Marks every model under src into dst (see the module's doc).

    jobs: worker processes (default: the CPU count). client (a
    distributed.Client) or scheduler (a Dask scheduler's address): run on that
    Dask cluster instead (meshmark.distributed; jobs is then the cluster's).
    bits / nbits / seed / target_psnr / **params: as for meshmark.embed, the
    same for every model. Returns a BatchResult; failures are in it and in the
    manifest, never raised.
    """
    from . import _api
    from ._convert import bits_string, fspath, seed_value

    src_s, dst_s = os.path.abspath(fspath(src, "src")), os.path.abspath(fspath(dst, "dst"))
    rec_s = os.path.abspath(fspath(record_dir, "record_dir")) if record_dir is not None else dst_s
    man_s = os.path.abspath(fspath(manifest, "manifest")) if manifest is not None else os.path.join(dst_s, MANIFEST_NAME)
    if not os.path.isdir(src_s):
        raise FileError(f"{src_s}: not a folder")
    if _inside(src_s, dst_s) or _inside(src_s, rec_s):
        raise InvalidInputError(f"the source folder {src_s} must not lie inside the output or record folder")
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise InvalidInputError(f"jobs must be a positive integer, got {jobs!r}")
    b = bits_string(bits) if bits is not None else None
    if nbits is not None and (isinstance(nbits, bool) or not isinstance(nbits, int) or nbits <= 0):
        raise InvalidInputError(f"nbits must be a positive integer, got {nbits!r}")
    if b is not None and nbits is not None and len(b) != nbits:
        raise InvalidInputError(f"bits has {len(b)} bits but nbits is {nbits}")
    base_seed = seed_value(seed) if seed is not None else None
    resolved = _api.make_params(**params).to_dict()  # checks the names and values now, not in every worker
    target = _api.target_value(target_psnr)
    settings: Dict[str, Any] = {"bits": b, "nbits": nbits, "seed": base_seed, "params": resolved}
    if target:
        settings["target_psnr"] = target  # absent without one: manifests from before the option stay current

    if client is not None and scheduler is not None:
        raise InvalidInputError("give a Dask client or a scheduler address, not both")
    models = find_models(src_s, exclude=(dst_s, rec_s))
    tasks: List[Dict[str, Any]] = []
    for rel in models:
        tasks.append(
            {
                "rel": rel,
                "src": os.path.join(src_s, rel),
                "out": os.path.join(dst_s, rel),
                "out_rel": os.path.relpath(os.path.join(dst_s, rel), os.path.dirname(man_s)).replace(os.sep, "/"),
                "record_path": os.path.join(rec_s, rel + RECORD_SUFFIX),
                "record_rel": os.path.relpath(os.path.join(rec_s, rel + RECORD_SUFFIX), os.path.dirname(man_s)).replace(
                    os.sep, "/"
                ),
                "bits": b,
                "nbits": nbits,
                "seed": base_seed,
                "params": dict(params),
                "target_psnr": target or None,
                "settings": settings,
            }
        )

    previous = read_manifest(man_s)
    with _engine(jobs, client, scheduler) as run:  # a cluster is reached before anything is written
        return _mark_all(tasks, previous, man_s, progress, run)


def _mark_all(
    tasks: List[Dict[str, Any]], previous: Dict[str, Dict[str, Any]], man_s: str, progress: bool,
    run: Callable[..., None],
) -> BatchResult:
    """Skips the models the previous manifest has up to date, runs the rest,
    appending each finished model's line, then rewrites the manifest whole."""
    log = _Manifest(man_s)
    bar = _Progress(len(tasks), progress)
    result = BatchResult(manifest=man_s)
    latest: Dict[str, Dict[str, Any]] = {}

    def done(entry: Dict[str, Any]) -> None:
        log.append(entry)
        latest[entry["path"]] = entry
        status = entry["status"]
        setattr(result, status, getattr(result, status) + 1)
        if status == "failed":
            bar.message(f"meshmark: embed-dir: {entry['path']}: {entry['reason']}")
        bar.update(status)

    try:
        todo = []
        for t in tasks:
            prev = previous.get(t["rel"])
            if prev is not None and _up_to_date(prev, t):
                entry = dict(prev)
                entry.update(status="skipped", reason="up to date (marked in an earlier run)")
                done(entry)
            else:
                todo.append(t)
        if todo:
            run(todo, done)
        # complete: one line per model, in path order
        log.rewrite(latest[t["rel"]] for t in tasks)
        _remove_temporaries(tasks)
    finally:
        bar.close()
        log.close()
    result.entries = [latest[t["rel"]] for t in tasks if t["rel"] in latest]
    return result


# ------------------------------------------------------------------ the command


def _param(text: str) -> tuple:
    name, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    try:
        v: Any = int(value)
    except ValueError:
        try:
            v = float(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: {value!r} is not a number") from None
    return name.strip().replace("-", "_"), v


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="meshmark embed-dir",
        description="Mark every model of a folder tree (OBJ/PLY/OFF/STL"
        + ("/glTF" if ".glb" in _formats() else "")
        + "), in parallel, resumably; one record per model and a manifest (JSON lines).",
        epilog="Exit status: 0 every model marked or up to date; 1 some models failed (see the manifest); "
        "2 bad usage; 3 unusable folders.",
    )
    p.add_argument("src", metavar="SRC", help="folder of models (searched recursively)")
    p.add_argument("dst", metavar="DST", help="output folder (same relative paths and formats)")
    p.add_argument("--record-dir", metavar="R", help="where the records go (default DST): R/PATH.record.json")
    p.add_argument("--manifest", metavar="M", help=f"manifest file (default DST/{MANIFEST_NAME})")
    p.add_argument("--jobs", "-j", type=int, metavar="N", help="worker processes (default: CPU count; local engine)")
    p.add_argument("--engine", choices=("local", "dask"), default="local",
                   help="local worker processes (default) or a Dask cluster (needs --scheduler)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="the Dask scheduler: tcp://host:8786 or a scheduler file (.json)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--bits", metavar="BITS", help="payload, e.g. 101100111000 (default: random bits)")
    g.add_argument("--nbits", type=int, metavar="N", help="number of random payload bits (default 12)")
    p.add_argument("--seed", type=int, metavar="S", help="seed for every model, as for meshmark embed (default: one per model from the clock)")
    p.add_argument(
        "--param", type=_param, action="append", default=[], metavar="NAME=VALUE",
        help="an embedding parameter (sigma, h, min_psnr, ...); repeatable",
    )
    p.add_argument("--target-psnr", type=float, metavar="DB",
                   help="a PSNR budget per model: the strongest mark that keeps it (as meshmark embed --target-psnr)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _formats() -> tuple:
    from .io import FORMATS

    return FORMATS


def cli(argv: Sequence[str]) -> int:
    """`meshmark embed-dir ...` (argv without the subcommand)."""
    parser = _parser()
    args = parser.parse_args(list(argv))
    if (args.engine == "dask") != (args.scheduler is not None):
        parser.error("--engine dask and --scheduler ADDRESS go together")
    try:
        r = embed_dir(
            args.src,
            args.dst,
            record_dir=args.record_dir,
            manifest=args.manifest,
            jobs=args.jobs,
            bits=args.bits,
            nbits=args.nbits,
            seed=args.seed,
            progress=not args.no_progress,
            target_psnr=args.target_psnr,
            scheduler=args.scheduler,
            **dict(args.param),
        )
    except InvalidInputError as e:
        print(f"meshmark: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"meshmark: error: {e}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("meshmark: embed-dir: interrupted; finished models are in the manifest, rerun to resume", file=sys.stderr)
        return 130
    print(
        f"embed-dir: {r.total} models: {r.marked} marked, {r.skipped} up to date, {r.failed} failed; "
        f"manifest {r.manifest}"
    )
    return 1 if r.failed else 0
