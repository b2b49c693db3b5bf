"""Executors: where the chunks of a sweep run (serial, local processes, Dask distributed).

A sweep (:mod:`prbcas.planar.sweep`) cuts its loads into chunks whose results do not depend on where they
run; an executor only decides where that is:

* serial (``executor=None``, the default): in this process;
* :class:`ProcessExecutor` (``executor="processes"``): local worker processes
  (:class:`concurrent.futures.ProcessPoolExecutor`, ``spawn`` start method, one thread each:
  ``OMP_NUM_THREADS=1``);
* :class:`DaskExecutor` (``executor="dask"``, ``pip install prbcas[dask]``): a Dask
  ``LocalCluster`` of single-threaded worker processes by default, or the cluster whose scheduler
  address is given.

Workers receive plain data: the beam pickles without its cache of CasADi Functions (its profiles
must then be numbers, expression strings or importable functions, not lambdas), the mesh, the
chunk's wrenches and the solver options; each worker process rebuilds the Functions once per
(beam, mesh) and keeps them for later chunks. Threads are never used over IPOPT, whose MUMPS is
not thread-safe: a thread pool is refused, and a lock serialises solves inside a worker process
that runs several threads (a Dask worker started with ``--nthreads`` > 1).
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import multiprocessing
import os
import pickle
import threading
from contextlib import contextmanager

_SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

# -- state kept in a worker process ---------------------------------------------------------------
_WORKER_OBJECTS: dict = {}
_WORKER_OBJECTS_MAX = 16
_WORKER_LOCK = threading.Lock()


def _single_thread_env() -> None:
    for k, v in _SINGLE_THREAD_ENV.items():
        os.environ[k] = v


def worker_object(obj):
    """The first object equal (by its pickle) to ``obj`` seen by this process, kept for reuse.

    A member (a beam, a rod) arrives in a worker without its cache of CasADi Functions; returning the
    one seen before lets the worker build those Functions once for all the chunks it solves. At most
    16 are kept (the most recent), so a sweep over many members does not grow without bound.
    """
    key = hashlib.sha256(pickle.dumps(obj)).hexdigest()
    kept = _WORKER_OBJECTS.pop(key, None) or obj
    _WORKER_OBJECTS[key] = kept  # most recent last
    while len(_WORKER_OBJECTS) > _WORKER_OBJECTS_MAX:
        _WORKER_OBJECTS.pop(next(iter(_WORKER_OBJECTS)))
    return kept


def worker_lock() -> threading.Lock:
    """The lock that serialises solves inside one worker process (IPOPT's MUMPS is not thread-safe)."""
    return _WORKER_LOCK


# -- executors -------------------------------------------------------------------------------------
class Executor:
    """Base of prbcas executors: ``map(fn, tasks)`` in order, ``close()``; usable as a context manager."""

    def map(self, fn, tasks):  # pragma: no cover - interface
        """Results of ``fn(task)`` for every task, in the order of ``tasks``."""
        raise NotImplementedError

    def close(self) -> None:
        """Release the executor's workers (nothing for the serial one)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class SerialExecutor(Executor):
    """Run the chunks one after the other in this process."""

    def map(self, fn, tasks):
        return [fn(t) for t in tasks]


@contextmanager
def _env(values: dict):
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class ProcessExecutor(Executor):
    """Local worker processes, one thread each.

    Parameters
    ----------
    max_workers : int, optional
        Number of processes (default ``os.cpu_count()``).
    start_method : {"spawn", "forkserver", "fork"}
        Multiprocessing start method (default "spawn": a fresh interpreter, safe with any library
        state; scripts using it need the usual ``if __name__ == "__main__":`` guard).

    Notes
    -----
    The pool starts on first use and is kept until :meth:`close`, so repeated solves reuse the
    workers and the Functions they built.
    """

    def __init__(self, max_workers: int | None = None, start_method: str = "spawn"):
        if max_workers is not None and (isinstance(max_workers, bool) or not isinstance(max_workers, int)
                                        or max_workers < 1):
            raise ValueError(f"max_workers must be an integer >= 1 or None, got {max_workers!r}")
        if start_method not in multiprocessing.get_all_start_methods():
            raise ValueError(f"start_method must be one of {multiprocessing.get_all_start_methods()}, "
                             f"got {start_method!r}")
        self.max_workers = max_workers or os.cpu_count() or 1
        self.start_method = start_method
        self._pool: cf.ProcessPoolExecutor | None = None

    def _ensure(self) -> cf.ProcessPoolExecutor:
        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(self.max_workers,
                                                mp_context=multiprocessing.get_context(self.start_method),
                                                initializer=_single_thread_env)
        return self._pool

    def map(self, fn, tasks):
        with _env(_SINGLE_THREAD_ENV):  # inherited by the worker processes started here
            pool = self._ensure()
            futures = [pool.submit(fn, t) for t in tasks]
        return [f.result() for f in futures]

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None


def dask_available() -> bool:
    """True when ``dask.distributed`` can be imported (the ``prbcas[dask]`` extra)."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


class DaskExecutor(Executor):
    """Chunks as tasks on a Dask distributed cluster.

    Parameters
    ----------
    address : str, optional
        Scheduler address of a running cluster (``"tcp://host:8786"``). Default: start a
        ``LocalCluster`` of ``n_workers`` single-threaded worker processes, closed by :meth:`close`.
    n_workers : int, optional
        Workers of the LocalCluster (default ``os.cpu_count()``).
    client : distributed.Client, optional
        Use this client instead (not closed by :meth:`close`).
    **cluster_kwargs
        Passed on to ``distributed.LocalCluster``.

    Notes
    -----
    On a real cluster, start the workers with ``--nthreads 1`` and install prbcas (and a C compiler,
    for the compiled engine) on them; a worker with several threads still solves one chunk at a time.
    """

    def __init__(self, address: str | None = None, n_workers: int | None = None, client=None, **cluster_kwargs):
        if not dask_available():
            raise ImportError("the Dask executor needs the optional extra: pip install 'prbcas[dask]'")
        self.address, self.n_workers, self.cluster_kwargs = address, n_workers, cluster_kwargs
        self._client, self._cluster, self._own_client = client, None, client is None

    @property
    def client(self):
        """The ``distributed.Client`` (started on first use)."""
        if self._client is None:
            from distributed import Client, LocalCluster

            if self.address is not None:
                self._client = Client(self.address)
            else:
                kw = {"n_workers": self.n_workers or os.cpu_count() or 1, "threads_per_worker": 1,
                      "processes": True, "dashboard_address": None}
                kw.update(self.cluster_kwargs)
                with _env(_SINGLE_THREAD_ENV):
                    self._cluster = LocalCluster(**kw)
                self._client = Client(self._cluster)
        return self._client

    def map(self, fn, tasks):
        client = self.client
        futures = client.map(fn, list(tasks), pure=False)
        return client.gather(futures)

    def close(self) -> None:
        if self._own_client and self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


# -- resolution and dispatch -----------------------------------------------------------------------
_NAMES = ("serial", "processes", "dask")


def resolve_executor(executor):
    """``(executor, owned)`` for an ``executor`` argument (of :func:`prbcas.solve_beams`, say).

    None and "serial" give ``(None, False)`` (run in this process); "processes" and "dask" give a
    new :class:`ProcessExecutor` / :class:`DaskExecutor` that the caller closes (``owned`` True);
    a prbcas :class:`Executor`, a :class:`concurrent.futures.ProcessPoolExecutor` or a
    ``distributed.Client`` is used as it is.

    Raises
    ------
    ValueError
        For a thread pool (IPOPT's MUMPS is not thread-safe) or anything else not listed.
    """
    if executor is None or executor == "serial":
        return None, False
    if isinstance(executor, str):
        if executor == "processes":
            return ProcessExecutor(), True
        if executor == "dask":
            return DaskExecutor(), True
        raise ValueError(f"executor must be None, one of {_NAMES} or an executor object, got {executor!r}")
    if isinstance(executor, SerialExecutor):
        return None, False
    if isinstance(executor, Executor):
        return executor, False
    if isinstance(executor, cf.ThreadPoolExecutor):
        raise ValueError("executor must not be a thread pool: IPOPT's MUMPS is not thread-safe; "
                         "use 'processes' or a ProcessPoolExecutor")
    if isinstance(executor, cf.ProcessPoolExecutor):
        return _PoolWrapper(executor), False
    if type(executor).__name__ == "Client" and hasattr(executor, "gather"):
        return DaskExecutor(client=executor), False
    raise ValueError(f"executor must be None, one of {_NAMES}, a prbcas.parallel.Executor, a "
                     f"ProcessPoolExecutor or a distributed.Client, got {type(executor).__name__}")


class _PoolWrapper(Executor):
    def __init__(self, pool):
        self.pool = pool

    def map(self, fn, tasks):
        return list(self.pool.map(fn, tasks))
