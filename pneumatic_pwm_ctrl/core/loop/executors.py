"""
One executor interface for batches of independent jobs.

In-process, a local process pool, or a Dask cluster (dask.distributed):

    ex = make_executor(workers=2)                 # local processes (default)
    ex = make_executor(dask='tcp://host:8786')    # a running Dask scheduler
    ex = make_executor(dask=client)               # an existing distributed.Client
    results = ex.run(fn, items, shared)           # fn(item, shared), in item order
    for i, result in ex.as_completed(fn, items, shared): ...

``shared`` is handed to every call (data all jobs need, e.g. a recorded run): the
process pool sends it to each worker once (at the pool's start when it is the same
object as before, through fork where available), Dask scatters it to the workers
once.  ``fn`` must be a module-level function (picklable).  dask is imported only by
:class:`DaskExecutor`.
"""

from concurrent.futures import as_completed, ProcessPoolExecutor
import multiprocessing
import os
from typing import Callable, Iterable, Iterator, Optional

_SHARED: dict = {}    # worker side: token -> shared object of the pool's initializer


def _init_worker(token, shared):
    _SHARED.clear()
    _SHARED[token] = shared


def _call(fn, item, token):
    return fn(item, _SHARED[token])


class SerialExecutor:
    """Run every job in this process, one after the other."""

    workers = 1

    def run(self, fn: Callable, items: Iterable, shared=None) -> list:
        """Return [fn(item, shared) for item in items]."""
        return [fn(item, shared) for item in items]

    def as_completed(self, fn: Callable, items: Iterable, shared=None) -> Iterator:
        """Yield (index, fn(item, shared)) as each job finishes."""
        for i, item in enumerate(items):
            yield i, fn(item, shared)

    def close(self) -> None:
        """Release nothing (for the common interface)."""

    def __enter__(self):
        """Return self."""
        return self

    def __exit__(self, *exc):
        """Close."""
        self.close()


class ProcessExecutor(SerialExecutor):
    """
    A local process pool (``fork`` where available, so compiled kernels load once).

    The pool is started at the first call and restarted only when ``shared`` is a
    different object than the one its workers hold.
    """

    def __init__(self, workers=None):
        self.workers = max(1, workers or min(2, os.cpu_count() or 1))
        self._pool = None
        self._token = None

    def _pool_for(self, shared):
        token = id(shared)
        if self._pool is None or token != self._token:
            self.close()
            try:
                ctx = multiprocessing.get_context('fork')
            except ValueError:
                ctx = None
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx,
                                             initializer=_init_worker,
                                             initargs=(token, shared))
            self._token = token
            self._shared = shared      # keep it alive: the token is its id
        return self._pool

    def run(self, fn: Callable, items: Iterable, shared=None) -> list:
        """Return [fn(item, shared) for item in items], computed on the pool."""
        pool = self._pool_for(shared)
        futures = [pool.submit(_call, fn, item, self._token) for item in items]
        return [f.result() for f in futures]

    def as_completed(self, fn: Callable, items: Iterable, shared=None) -> Iterator:
        """Yield (index, result) as the pool's jobs finish."""
        pool = self._pool_for(shared)
        futures = {pool.submit(_call, fn, item, self._token): i for i, item in enumerate(items)}
        for f in as_completed(futures):
            yield futures[f], f.result()

    def close(self) -> None:
        """Shut the pool down."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None


class DaskExecutor(SerialExecutor):
    """Jobs on a Dask cluster: ``address`` of a scheduler, or a distributed.Client."""

    def __init__(self, address):
        try:
            from distributed import Client
        except ImportError:
            raise RuntimeError('--dask needs dask.distributed: pip install "dask[distributed]"'
                               ) from None
        self._own = not hasattr(address, 'scatter')
        self.client = Client(address) if self._own else address
        self.workers = max(1, sum(self.client.nthreads().values()))
        self._shared_key = None
        self._shared_future = None

    def _scatter(self, shared):
        if self._shared_future is None or self._shared_key != id(shared):
            # One object under a fresh key: a dict would be scattered value by value under
            # its own keys, and a later dict with the same keys would get the old values.
            self._shared_future = self.client.scatter([shared], broadcast=True, hash=False)[0]
            self._shared_key = id(shared)
            self._shared = shared
        return self._shared_future

    def run(self, fn: Callable, items: Iterable, shared=None) -> list:
        """Return [fn(item, shared) for item in items], computed on the cluster."""
        items = list(items)
        futures = self.client.map(fn, items, [self._scatter(shared)] * len(items), pure=False)
        return self.client.gather(futures)

    def as_completed(self, fn: Callable, items: Iterable, shared=None) -> Iterator:
        """Yield (index, result) as the cluster's jobs finish."""
        from distributed import as_completed as dask_completed
        items = list(items)
        futures = self.client.map(fn, items, [self._scatter(shared)] * len(items), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for f in dask_completed(futures):
            yield index[f.key], f.result()

    def close(self) -> None:
        """Close the client if this executor opened it."""
        if self._own:
            self.client.close()


def make_executor(workers: Optional[int] = None, dask=None):
    """Return a DaskExecutor for ``dask``, else a ProcessExecutor (Serial for 1 worker)."""
    if dask is not None:
        return DaskExecutor(dask)
    if workers == 1:
        return SerialExecutor()
    return ProcessExecutor(workers)
