"""Independent tasks run side by side: each in a fresh local process, or on a Ray cluster.

Every task gets a process of its own (a new local process, or a Ray worker that exits
after one call), so no per-process state (caches, a library's global generator, memory a
task leaves behind) passes from one task to the next whatever the number of workers: a
batch gives the same results with 1 job, 8 jobs or a cluster. Results come back in the order of the
tasks, as soon as a task and those before it are done.

Ctrl-C (``KeyboardInterrupt`` in the caller) stops every worker before it propagates:
local processes are terminated, Ray tasks cancelled."""

from __future__ import annotations

import multiprocessing as mp
import signal
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any, TypeVar

from manipulation.errors import ManipError

T = TypeVar("T")
R = TypeVar("R")

# imported once by the fork server, so that a worker starts in milliseconds, not seconds
PRELOAD = ["manipulation.planning.planner", "manipulation.scene"]


class RayMissing(ManipError):
    """``--ray`` was given and Ray is not installed."""

    exit_code = 2


class RayUnreachable(ManipError):
    """No Ray cluster answers at the address given."""

    exit_code = 2


@dataclass(frozen=True)
class Workers:
    """Where tasks run: ``jobs`` local processes at a time, or a Ray cluster at ``ray``
    (an address such as ``"10.0.0.5:6379"``, or ``"auto"`` for the one this machine is
    part of); a Ray session already started in this process is used as it is."""

    jobs: int = 1
    ray: str | None = None

    def describe(self) -> str:
        return f"Ray cluster {self.ray}" if self.ray is not None else f"{self.jobs} local process(es)"


def run_each(task: Callable[[T], R], items: Sequence[T], workers: Workers,
             died: Callable[[T, str], R]) -> Iterator[R]:
    """``task(item)`` for every item, each in a fresh process, in the order of ``items``.

    ``task`` must be a module-level function (it is pickled by name) that returns its
    failures as results; a worker that dies without a result (a crash, killed for memory)
    gives ``died(item, why)`` instead."""
    if workers.ray is not None:
        return _on_ray(task, items, workers.ray, died)
    return _in_processes(task, items, max(1, workers.jobs), died)


def _context() -> Any:
    """A fork server where the platform has one (a worker forks from a process that has
    imported the pipeline but holds no GL context or solver state), else fresh interpreters."""
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(PRELOAD)
        return ctx
    return mp.get_context("spawn")


def _child(task: Callable[[T], R], item: T, conn: Connection) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle: it stops us
    conn.send(task(item))
    conn.close()


def _in_processes(task: Callable[[T], R], items: Sequence[T], jobs: int, died: Callable[[T, str], R]) -> Iterator[R]:
    ctx = _context()
    waiting = deque(range(len(items)))
    running: dict[int, tuple[Any, Connection]] = {}
    done: dict[int, R] = {}
    given = 0
    try:
        while given < len(items):
            while waiting and len(running) < jobs:
                k = waiting.popleft()
                receive, send = ctx.Pipe(duplex=False)
                process = ctx.Process(target=_child, args=(task, items[k], send), daemon=True)
                process.start()
                send.close()  # so that the pipe reads end-of-file when the child is gone
                running[k] = (process, receive)
            ready = set(wait([c for _, c in running.values()] + [p.sentinel for p, _ in running.values()]))
            for k, (process, receive) in list(running.items()):
                if receive in ready or process.sentinel in ready:
                    done[k] = _result(process, receive, lambda why, k=k: died(items[k], why))
                    del running[k]
            while given in done:
                yield done.pop(given)
                given += 1
    finally:
        for process, receive in running.values():
            process.terminate()
        for process, receive in running.values():
            process.join()
            receive.close()


def _result(process: Any, receive: Connection, died: Callable[[str], R]) -> R:
    try:
        result = receive.recv()
    except EOFError:
        process.join()
        result = died(f"its process ended with exit code {process.exitcode} before giving a result")
    process.join()
    receive.close()
    return result


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise RayMissing("--ray needs Ray, which is not installed: install the 'cluster' extra "
                         "(pip install -e \".[cluster]\" in a checkout of manip, or pip install ray), "
                         "or run the batch on this machine with --jobs N.") from None
    return ray


CONNECT_TIMEOUT_S = 5.0
START_HINT = ("Start one with 'ray start --head' on this machine and 'ray start --address HEAD:6379' on the others, "
              "then give --ray auto or the head's address.")


def _connect(ray: Any, address: str) -> bool:
    """Join the cluster at ``address`` unless this process already has; True when it joined."""
    if ray.is_initialized():
        return False
    _check_reachable(address)
    try:
        ray.init(address=address, log_to_driver=False)
    except (ConnectionError, ValueError, RuntimeError) as e:
        raise RayUnreachable(f"no Ray cluster at '{address}' ({e}). {START_HINT}") from None
    return True


def _check_reachable(address: str) -> None:
    """A ``HOST:PORT`` that does not answer fails in seconds (Ray itself retries for minutes)."""
    import socket

    host, sep, port = address.rpartition(":")
    if not sep or "://" in address or not port.isdigit():
        return  # "auto", or a client URL Ray resolves itself
    try:
        socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as e:
        raise RayUnreachable(f"no Ray cluster answers at '{address}' ({e.strerror or e}). {START_HINT}") from None


def _on_ray(task: Callable[[T], R], items: Sequence[T], address: str, died: Callable[[T, str], R]) -> Iterator[R]:
    ray = _import_ray()
    joined = _connect(ray, address)
    # max_calls=1: the worker process exits after its task, so the next task starts afresh
    remote = ray.remote(num_cpus=1, max_calls=1)(task)
    refs = []
    try:
        refs = [remote.remote(item) for item in items]
        for item, ref in zip(items, refs):
            try:
                yield ray.get(ref)
            except ray.exceptions.RayError as e:
                yield died(item, f"its Ray worker failed: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}")
    finally:
        _, unfinished = ray.wait(refs, num_returns=len(refs), timeout=0) if refs else ([], [])
        for ref in unfinished:
            ray.cancel(ref, force=True)
        if joined:
            ray.shutdown()
