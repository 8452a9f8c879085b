"""A dataset on a Ray cluster: ``render_dataset(manifest, out_dir)``.

Each worker is a Ray actor that holds the parsed manifest and renders whole items on its
cores (an item's scene is loaded once, its BVH built once, its views rendered back to
back, as ``raylit dataset`` does); items are actor tasks with retries, and an actor that
dies is restarted. Outputs follow ``raylit dataset``'s rules (``docs/datasets.md``):
``out_dir/<id>/<view>.<output>``, then ``done.json`` written last and atomically, so an
item rendered again after a worker died is redone from scratch and an item already done is
skipped. ``out_dir`` must be a folder every worker sees (a shared file system).

Ray is imported by this module alone: ``import raylit`` never needs it.
"""

from __future__ import annotations

import os
from typing import Any, Callable, Dict, List, Optional, Sequence

import ray

from . import _raylit

__all__ = ["render_dataset"]


class _Worker:
    """One actor: the manifest parsed once, items rendered on ``threads`` threads."""

    def __init__(self, manifest: str, out_dir: str, options: Dict[str, Any]) -> None:
        self.manifest = _raylit.Manifest(manifest)
        self.out_dir = out_dir
        self.options = options

    def pid(self) -> int:
        return os.getpid()

    def render(self, index: int) -> Dict[str, Any]:
        return self.manifest.render_item(index, self.out_dir, **self.options)


def render_dataset(
    manifest: "os.PathLike[str] | str",
    out_dir: "os.PathLike[str] | str",
    num_workers: Optional[int] = None,
    *,
    cpus_per_worker: int = 1,
    views_per_item: int = 8,
    width: int = 512,
    height: int = 512,
    timeout: Optional[float] = None,
    max_retries: int = 3,
    max_restarts: int = 3,
    items: Optional[Sequence[int]] = None,
    on_workers: Optional[Callable[[List[Any]], None]] = None,
) -> Dict[str, List[str]]:
    """Renders every item of ``manifest`` (or those of ``items``, indices from 0) into
    ``out_dir`` on the Ray cluster of ``ray.init()`` (started with its defaults when it
    is not running).

    ``num_workers`` actors (default: the cluster's CPUs / ``cpus_per_worker``) each use
    ``cpus_per_worker`` cores. A task whose actor dies is retried up to ``max_retries``
    times on the restarted actor (``max_restarts`` restarts per actor); an item still
    unrendered after that is handed to another worker, and listed as failed when none is
    left. ``views_per_item``, ``width``, ``height`` and ``timeout`` (seconds per item) are
    ``raylit dataset``'s options. ``on_workers`` is called with the actor handles once
    they exist (each has a ``pid`` method), e.g. to watch them.

    Returns ``{"rendered": [...], "skipped": [...], "failed": [...]}`` (item ids); failed
    items are also appended to ``out_dir/failed.jsonl``, as ``raylit dataset`` does.
    """
    out_dir = os.fspath(out_dir)
    manifest = os.path.abspath(os.fspath(manifest))
    parsed = _raylit.Manifest(manifest)  # a bad line raises here, before any work
    ids = parsed.ids()
    todo = list(range(len(ids)) if items is None else items)
    if not ray.is_initialized():
        ray.init()
    if num_workers is None:
        cpus = ray.cluster_resources().get("CPU", 1)
        num_workers = max(1, int(cpus // cpus_per_worker))
    num_workers = max(1, min(num_workers, len(todo) or 1))
    options = dict(
        views_per_item=views_per_item,
        width=width,
        height=height,
        timeout=timeout,
        threads=cpus_per_worker,
    )
    actor = ray.remote(
        num_cpus=cpus_per_worker,
        max_restarts=max_restarts,
        max_task_retries=max_retries,
    )(_Worker)
    workers = [actor.remote(manifest, os.path.abspath(out_dir), options) for _ in range(num_workers)]
    if on_workers is not None:
        on_workers(workers)
    result: Dict[str, List[str]] = {"rendered": [], "skipped": [], "failed": []}
    queue = list(reversed(todo))
    attempts: Dict[int, int] = {}
    pending: Dict[Any, Any] = {}
    alive = list(workers)

    def submit(worker: Any) -> None:
        if queue:
            index = queue.pop()
            pending[worker.render.remote(index)] = (worker, index)

    while True:
        busy = {id(w) for w, _ in pending.values()}
        for w in alive:
            if queue and id(w) not in busy:
                submit(w)
                busy.add(id(w))
        if not pending:
            break
        ready, _ = ray.wait(list(pending), num_returns=1)
        worker, index = pending.pop(ready[0])
        try:
            outcome = ray.get(ready[0])
        except ray.exceptions.RayError as e:
            # The actor died past its restarts, or the task past its retries: the item
            # goes to another worker (done.json makes a second attempt safe).
            attempts[index] = attempts.get(index, 0) + 1
            alive = [w for w in alive if w is not worker]
            if alive and attempts[index] <= max_retries:
                queue.append(index)
            else:
                _record_failure(out_dir, ids[index], f"worker lost: {e}")
                result["failed"].append(ids[index])
            continue
        status = outcome["status"]
        result[status if status in ("rendered", "skipped") else "failed"].append(outcome["id"])
    for index in queue:  # no worker left
        _record_failure(out_dir, ids[index], "no worker left")
        result["failed"].append(ids[index])
    return result


def _record_failure(out_dir: str, item_id: str, error: str) -> None:
    """One line of ``failed.jsonl`` in one write (O_APPEND), as ``raylit dataset``."""
    import json

    os.makedirs(out_dir, exist_ok=True)
    line = json.dumps({"id": item_id, "error": error, "shard": "ray"}) + "\n"
    fd = os.open(os.path.join(out_dir, "failed.jsonl"), os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line.encode())
    finally:
        os.close(fd)
