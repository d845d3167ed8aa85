"""Where the runs of a bench or a sweep execute: in-process, or on a Dask cluster (a
``LocalCluster`` on this machine, or an existing scheduler), one task per run, the same code
path per task either way (see :doc:`/sweeps`)."""

from __future__ import annotations

import contextlib
import importlib
import logging
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from linmpc.errors import MissingDependency, install_line

log = logging.getLogger("linmpc")

T = TypeVar("T")


def engine(
    tasks: Sequence[T],
    workers: int | None,
    scheduler: str | None,
    fn: Callable[[T], dict[str, Any]],
) -> Iterator[dict[str, Any]]:
    """``fn`` of each task as it finishes: in-process (in order) when neither ``workers`` nor
    ``scheduler`` is given, or for a single task with ``workers`` (a ``LocalCluster`` takes
    longer to start than one run takes); else through Dask (in the order they finish).

    Parameters
    ----------
    tasks : sequence
        What to run; each must pickle, for Dask.
    workers : int, optional
        Start a Dask ``LocalCluster`` of this many single-threaded worker processes.
    scheduler : str, optional
        The address of an existing Dask scheduler, e.g. ``tcp://127.0.0.1:8786``.
    fn : callable
        Runs one task (it must pickle too, for Dask: a module-level function or an instance).
    """
    if scheduler is None and (workers is None or len(tasks) <= 1):
        if workers is not None:  # a LocalCluster takes seconds to start: more than one run
            log.info("one run: in this process, without starting %d Dask workers", workers)
        for task in tasks:
            yield fn(task)
        return
    with _quiet_dask():
        client, cluster = _client(workers, scheduler)
        try:
            as_completed = importlib.import_module("distributed").as_completed
            log.info("dask dashboard: %s", client.dashboard_link)
            futures = client.map(fn, list(tasks), pure=False)
            for future in as_completed(futures):
                yield future.result()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()


@contextlib.contextmanager
def _quiet_dask() -> Iterator[None]:
    """Dask's own log records only from ERROR up while a cluster runs, and those as one line
    each through the ``linmpc`` logger: a worker's death, a restart or an interrupted shutdown
    otherwise print Dask's multi-line records and tracebacks. What a run's caller must know
    (a task that failed, a killed worker) reaches it as the task's exception."""
    dask_log = logging.getLogger("distributed")
    saved = dask_log.level, dask_log.propagate, list(dask_log.handlers)
    relay = _OneLine(logging.ERROR)  # its sub-loggers set their own levels: filter here
    dask_log.setLevel(logging.ERROR)
    dask_log.handlers = [relay]
    dask_log.propagate = False
    try:
        yield
    finally:
        dask_log.setLevel(saved[0])
        dask_log.propagate = saved[1]
        dask_log.handlers = saved[2]


class _OneLine(logging.Handler):
    """Hands a Dask record on to the ``linmpc`` logger as its first line, without traceback."""

    def emit(self, record: logging.LogRecord) -> None:
        first = record.getMessage().strip().splitlines()[:1] or [""]
        log.log(record.levelno, "dask: %s", first[0])


def progress_bar(total: int, enabled: bool, name: str) -> Any:
    """A tqdm bar of ``total`` runs named ``name``, or None (disabled, or tqdm not installed).

    Parameters
    ----------
    total : int
        Runs to come.
    enabled : bool
        Whether to show one.
    name : str
        The bar's label.
    """
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc=name, unit="run")  # left on screen: the summary line


def _client(workers: int | None, scheduler: str | None) -> tuple[Any, Any]:
    try:
        dask: Any = importlib.import_module("dask")
        distributed: Any = importlib.import_module("distributed")
    except ImportError as exc:
        raise MissingDependency(
            f"--workers and --scheduler need Dask ({exc}): "
            + install_line("'dask[distributed]'", "dask")
        ) from None
    # One BLAS thread per task: set in the workers' environment before numpy loads there.
    one = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    dask.config.set({"distributed.nanny.pre-spawn-environ": one})
    if scheduler is not None:
        return distributed.Client(scheduler), None
    with _workers_ignore_ctrl_c():
        cluster = distributed.LocalCluster(
            n_workers=int(workers or 1),
            silence_logs=logging.CRITICAL,  # the workers' own records (see _quiet_dask)
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
        )
    return distributed.Client(cluster), cluster


@contextlib.contextmanager
def _workers_ignore_ctrl_c() -> Iterator[None]:
    """SIGINT ignored while the LocalCluster spawns its worker processes, which inherit it: a
    Ctrl-C at the terminal reaches every process of the group, and each worker printed its own
    KeyboardInterrupt traceback. The command itself takes it and shuts the cluster down."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
