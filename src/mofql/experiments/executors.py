"""Where a sweep's runs execute: a local process pool or a Dask cluster, and how to stop it."""

from __future__ import annotations

import concurrent.futures as cf
import sys
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from typing import Any

#: Seconds to keep trying to reach a Dask scheduler, by default.
SCHEDULER_TIMEOUT = 10.0


class SweepError(ValueError):
    """A sweep file or folder that cannot be used, with the reason."""


def worker_setup() -> None:
    """Worker initialiser. Ctrl-C at a terminal reaches every process of the group: workers
    ignore SIGINT, and the sweep process stops them (see :func:`stop_pool`). On Linux the
    worker also ends when the sweep process dies (even by SIGKILL), so that no orphan keeps
    writing into a folder a resumed sweep is redoing."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        import ctypes

        pr_set_pdeathsig = 1
        with suppress(OSError):
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(pr_set_pdeathsig, signal.SIGKILL)


@contextmanager
def executor(
    workers: int, scheduler: str | None, timeout: float = SCHEDULER_TIMEOUT
) -> Iterator[cf.Executor]:
    if scheduler is None:
        import multiprocessing as mp

        with cf.ProcessPoolExecutor(
            max_workers=workers, mp_context=mp.get_context("spawn"), initializer=worker_setup
        ) as ex:
            yield ex
        return
    import logging

    from distributed import Client

    # The client logs its transient retries ("Couldn't gather ..., rescheduling") as warnings,
    # which would break the command's one-line output: only errors are shown.
    logging.getLogger("distributed.client").setLevel(logging.ERROR)
    try:
        client: Any = Client(scheduler, timeout=timeout)  # type: ignore[no-untyped-call]
    except ValueError as exc:
        raise SweepError(f"--scheduler {scheduler!r}: {exc}") from None
    except OSError as exc:
        # Unreachable: an environment fault (exit 1), said in one line.
        raise OSError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
    try:
        yield client.get_executor()
    finally:
        client.close()


def check_scheduler(scheduler: str) -> None:
    """Refuse a scheduler address that cannot work (Dask missing, no port) before anything is
    written."""
    try:
        from distributed.comm.addressing import parse_address, parse_host_port
    except ModuleNotFoundError:
        raise SweepError(
            "--scheduler needs Dask: pip install '.[dask]' in a clone of mofql"
        ) from None
    try:
        protocol, location = parse_address(scheduler)
        if protocol in ("tcp", "tls"):
            parse_host_port(location)
    except ValueError as exc:
        raise SweepError(
            f"--scheduler {scheduler!r} is not a scheduler address like tcp://HOST:PORT ({exc})"
        ) from None


def stop_pool(ex: cf.Executor, futures: dict[cf.Future[Any], Any]) -> None:
    """Stop at once: cancel what is queued, start nothing new, end the running runs (their
    folders are unfinished and a resumed sweep redoes them)."""
    dask = not isinstance(ex, cf.ProcessPoolExecutor)
    if dask:
        # Dask's client logs its own cancelled fetches as errors with tracebacks, from its event
        # loop's thread as soon as a future is cancelled: they are the cancellation asked for,
        # so its loggers are quietened before the first cancel.
        import logging

        for name in ("distributed", "tornado.application"):
            logging.getLogger(name).setLevel(logging.CRITICAL)
    for fut in futures:
        fut.cancel()
    if not dask:
        processes = list((getattr(ex, "_processes", None) or {}).values())
        ex.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            with suppress(Exception):
                process.terminate()
        for process in processes:
            with suppress(Exception):
                process.join(timeout=5)
    else:
        # Dask: cancel every task on the cluster, and let the cancellations reach the client's
        # futures before the client closes (else its event loop logs the closed connection of a
        # result still being fetched). A task already running on a worker cannot be stopped:
        # it may finish, and then counts on the resume.
        ex.shutdown(wait=False)
        cf.wait(list(futures), timeout=5)
