"""Where the study's runs execute: one code path, several executors.

The runs are independent of each other, so the study submits each one as a task to a
``concurrent.futures.Executor`` and collects the records as they complete:

  ``serial``         in this process, one after the other (the reference for the tests);
  ``processes``      local worker processes (``ProcessPoolExecutor``, spawned), the default;
  ``dask``           a dask.distributed ``LocalCluster`` on this machine (one thread per worker process);
  ``tcp://host:port`` (any dask scheduler address) an existing dask.distributed cluster.

Dask's executor is ``Client.get_executor(pure=False)``, a ``concurrent.futures.Executor`` whose futures
are ``concurrent.futures.Future``: the study's loop does not know which one it runs on. Every worker
must have this package installed (the same version) and, for the FMU rows, see the FMUs' cache
directory (``ANCF_MODEL_CACHE_DIR``; a shared file system on a real cluster). BLAS is limited to one
thread in the workers (the matrices are tens of rows; extra threads only cost time and would escape
the per-thread CPU clock): local workers get OPENBLAS_NUM_THREADS=1 etc. in their environment; on a
remote cluster, start the workers with it.
"""
import concurrent.futures as cf
import multiprocessing
import os
from contextlib import contextmanager

BLAS_ONE_THREAD = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
SCHEDULERS = ("serial", "processes", "dask")


class DaskUnavailable(ImportError):
    """dask.distributed is not installed (``pip install -e ".[scale]"``)."""


class SerialExecutor(cf.Executor):
    """Runs each task when it is submitted, in this process."""

    def submit(self, fn, *args, **kwargs):
        future = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - delivered through the future, as the pools do
            future.set_exception(exc)
        return future


def check_scheduler(scheduler):
    """ValueError unless ``scheduler`` is one of SCHEDULERS or a dask scheduler address."""
    if scheduler in SCHEDULERS or "://" in str(scheduler):
        return scheduler
    raise ValueError(f"scheduler must be one of {list(SCHEDULERS)} or a dask scheduler address "
                     f"(tcp://host:port), got {scheduler!r}")


def _import_distributed():
    try:
        import distributed
    except ImportError as exc:
        raise DaskUnavailable(f"dask.distributed is not installed ({exc}); pip install -e \".[scale]\"") from exc
    return distributed


def _init_worker():
    import ancf_model  # noqa: F401  (before numpy: one BLAS thread)


@contextmanager
def executor(scheduler="processes", workers=None):
    """A ``concurrent.futures.Executor`` for ``scheduler`` with ``workers`` workers (local schedulers;
    default: the number of cores). Yields (executor, description)."""
    check_scheduler(scheduler)
    workers = workers or os.cpu_count() or 1
    if scheduler == "serial":
        yield SerialExecutor(), "serial (this process)"
        return
    saved = {k: os.environ.get(k) for k in BLAS_ONE_THREAD}
    os.environ.update(BLAS_ONE_THREAD)          # inherited by the worker processes
    try:
        if scheduler == "processes":
            with cf.ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                        initializer=_init_worker) as pool:
                yield pool, f"{workers} local processes"
            return
        distributed = _import_distributed()
        if scheduler == "dask":
            with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                          dashboard_address=None, silence_logs=40) as cluster, \
                    distributed.Client(cluster) as client:
                yield client.get_executor(pure=False), f"dask LocalCluster, {workers} workers x 1 thread"
            return
        with distributed.Client(scheduler) as client:
            n = len(client.scheduler_info().get("workers", {}))
            yield client.get_executor(pure=False), f"dask scheduler {scheduler} ({n} workers)"
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
