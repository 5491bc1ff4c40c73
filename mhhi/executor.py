"""Run independent jobs in parallel: inline, on a local process pool, or on a Dask cluster.

``make_executor(workers=None, scheduler=None)`` returns an :class:`Executor` whose
``map(fn, items)`` yields ``(item, result)`` pairs *as jobs finish* (not in input order).
A job that raises yields ``(item, exception)`` instead (the exception object, with the
remote traceback attached where the backend keeps it); the other jobs are unaffected.

Backends
--------
* ``workers=1``: inline, in this process, in input order (no pickling; easiest to debug).
* ``workers=None`` or ``N > 1``: a local :class:`concurrent.futures.ProcessPoolExecutor`
  with ``N`` (default ``os.cpu_count()``) processes. ``fn`` and the items must pickle
  (module-level functions).
* ``scheduler="tcp://host:8786"`` (or a ``dask.distributed.LocalCluster`` / ``Client``
  object, handy in tests): a Dask distributed ``Client``; ``workers`` is then ignored (the
  cluster decides). Dask is imported only here; without it :class:`DaskMissingError` says
  ``pip install "mhhi[distributed]"`` (it is also a ``ValueError``, so the CLI reports it as
  bad input: one line, exit status 2).

Workers may keep per-process caches (module globals) between jobs, e.g. a renderer that
cannot be pickled: each process builds it once.
"""
from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any

DASK_HINT = 'pip install "mhhi[distributed]"'


class DaskMissingError(ImportError, ValueError):
    """A Dask scheduler was given but ``dask.distributed`` cannot be imported.

    An ``ImportError`` (what it is) and a ``ValueError`` (the ``scheduler`` argument cannot be
    used here), so the commands that report bad input (``mhhi bench``, ``mhhi synth``) print
    it as one line instead of a traceback."""


def require_dask(scheduler: Any = None) -> None:
    """Raise :class:`DaskMissingError` (with the install command) unless ``dask.distributed``
    imports; callers may run it before long work that ends on a Dask executor."""
    import importlib

    try:
        importlib.import_module("dask.distributed")
    except ImportError as exc:
        given = f" ({scheduler!r})" if isinstance(scheduler, str) else ""
        raise DaskMissingError(
            f"a Dask scheduler was given{given} but dask.distributed is not installed "
            f"({exc}); install it with: {DASK_HINT}"
        ) from None


class Executor:
    """Base class: ``map(fn, items)`` yields ``(item, result or exception)`` as jobs finish."""

    kind = "base"

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any]]:  # pragma: no cover
        raise NotImplementedError

    def close(self) -> None:
        pass

    def __enter__(self) -> "Executor":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class InlineExecutor(Executor):
    """Run every job here, one after the other, in input order."""

    kind = "inline"

    def map(self, fn, items):
        for item in items:
            try:
                result = fn(item)
            except Exception as exc:  # reported, not raised: the other jobs go on
                result = exc
            yield item, result


def _ignore_sigint() -> None:
    """Pool workers leave Ctrl-C to the parent: each moves to a process group of its own (the
    terminal's SIGINT goes to the foreground group only) and ignores SIGINT. Ignoring alone is not
    enough: Mitsuba installs its own SIGINT handler during a render, which cancels the render (a
    partial image) before restoring the ignored one. The parent reports the interrupt, once, while
    each worker finishes (and atomically writes) its job."""
    import signal

    if hasattr(os, "setpgrp"):
        os.setpgrp()
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class ProcessExecutor(Executor):
    """A local process pool (``concurrent.futures.ProcessPoolExecutor``)."""

    kind = "process"

    def __init__(self, workers: int) -> None:
        self.workers = int(workers)
        self._pool = None

    def _get_pool(self):
        if self._pool is None:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            # 'spawn': the parent may hold threads (Mitsuba/Dr.Jit, numba) that fork would copy
            # in an inconsistent state
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=mp.get_context("spawn"),
                                             initializer=_ignore_sigint)
        return self._pool

    def map(self, fn, items):
        from concurrent.futures import as_completed

        pool = self._get_pool()
        futures = {pool.submit(fn, item): item for item in items}
        try:
            for fut in as_completed(futures):
                exc = fut.exception()
                yield futures[fut], (exc if exc is not None else fut.result())
        finally:
            for fut in futures:
                fut.cancel()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __repr__(self) -> str:
        return f"ProcessExecutor(workers={self.workers})"


class DaskExecutor(Executor):
    """Jobs on a Dask distributed cluster (``Client(scheduler)``)."""

    kind = "dask"

    def __init__(self, scheduler: Any) -> None:
        require_dask(scheduler)
        from dask.distributed import Client

        self.scheduler = scheduler
        self._own = not isinstance(scheduler, Client)
        self.client = Client(scheduler) if self._own else scheduler

    def map(self, fn, items):
        from dask.distributed import as_completed

        items = list(items)
        # pure=False: every job runs (Dask would otherwise deduplicate equal calls by key)
        futures = self.client.map(fn, items, pure=False)
        by_key = {f.key: item for f, item in zip(futures, items)}
        try:
            for fut in as_completed(futures):
                item = by_key[fut.key]
                if fut.status == "error":
                    yield item, fut.exception()
                else:
                    yield item, fut.result()
        finally:
            for fut in futures:
                fut.release()

    def close(self) -> None:
        if self._own and self.client is not None:
            self.client.close()
            self.client = None

    def __repr__(self) -> str:
        return f"DaskExecutor(scheduler={self.scheduler!r})"


def make_executor(workers: int | None = None, scheduler: Any = None) -> Executor:
    """The executor for ``workers`` local processes or a Dask ``scheduler`` (see module doc).

    ``workers=1`` runs inline; ``None`` means ``os.cpu_count()`` processes (inline on a
    one-core machine). ``scheduler`` (an address such as ``"tcp://10.0.0.5:8786"``, a
    ``LocalCluster`` or a ``Client``) selects Dask and takes precedence over ``workers``.
    """
    if scheduler is not None:
        return DaskExecutor(scheduler)
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    return InlineExecutor() if workers == 1 else ProcessExecutor(workers)


__all__ = ["Executor", "InlineExecutor", "ProcessExecutor", "DaskExecutor", "make_executor", "require_dask",
           "DaskMissingError", "DASK_HINT"]
