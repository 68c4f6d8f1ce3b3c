"""``manipulation.parallel``: a fresh process per task, results in order, a dead worker
named, Ctrl-C stops the workers."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import pytest

from manipulation.parallel import RayMissing, Workers, run_each


def pid_and_square(x: int) -> tuple[int, int]:
    time.sleep(0.05 * (3 - x))  # later tasks finish first: the order must still be the tasks'
    return os.getpid(), x * x


def dies_on_two(x: int) -> int:
    if x == 2:
        os._exit(3)
    return x


def sleeps_after_noting_its_pid(path: str) -> None:
    Path(path).write_text(str(os.getpid()))
    time.sleep(60)


def died(item, why: str) -> str:
    return f"{item}: {why}"


def test_each_task_in_its_own_process_results_in_order() -> None:
    out = list(run_each(pid_and_square, [0, 1, 2, 3], Workers(jobs=2), died))
    assert [sq for _, sq in out] == [0, 1, 4, 9]
    assert len({pid for pid, _ in out} | {os.getpid()}) == 5


def test_a_worker_that_dies_is_named_and_the_batch_goes_on() -> None:
    out = list(run_each(dies_on_two, [1, 2, 3], Workers(jobs=2), died))
    assert out[0] == 1 and out[2] == 3
    assert out[1] == "2: its process ended with exit code 3 before giving a result"


def interrupt_when_written(paths: list[str], main: int) -> None:
    deadline = time.monotonic() + 30
    while not all(Path(p).exists() and Path(p).read_text() for p in paths) and time.monotonic() < deadline:
        time.sleep(0.05)
    signal.pthread_kill(main, signal.SIGINT)  # as Ctrl-C: KeyboardInterrupt in the main thread


def test_ctrl_c_stops_the_workers(tmp_path: Path) -> None:
    # Python's own Ctrl-C handler: a test run started in the background by a shell
    # without job control inherits SIGINT ignored, which Python then keeps
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    notes = [str(tmp_path / f"pid{k}") for k in range(2)]
    threading.Thread(target=interrupt_when_written, args=(notes, threading.main_thread().ident), daemon=True).start()
    try:
        with pytest.raises(KeyboardInterrupt):
            list(run_each(sleeps_after_noting_its_pid, notes + notes, Workers(jobs=2), died))
    finally:
        signal.signal(signal.SIGINT, previous)
    for note in notes:
        with pytest.raises(ProcessLookupError):  # terminated and reaped
            os.kill(int(Path(note).read_text()), 0)


def test_ray_missing_is_a_clear_error(monkeypatch) -> None:
    monkeypatch.setitem(__import__("sys").modules, "ray", None)  # import ray fails
    with pytest.raises(RayMissing, match=r"\.\[cluster\]"):
        next(run_each(pid_and_square, [1], Workers(ray="auto"), died))


def test_a_ray_address_that_does_not_answer_fails_fast() -> None:
    pytest.importorskip("ray", reason="Ray is not installed: pip install -e \".[cluster]\"")
    from manipulation.parallel import RayUnreachable

    with pytest.raises(RayUnreachable, match="no Ray cluster answers at '127.0.0.1:1'.*ray start --head"):
        next(run_each(pid_and_square, [1], Workers(ray="127.0.0.1:1"), died))
