"""Where trials run. A backend has one method, ``map(fn, items)``: it runs ``fn(item)`` for every item and yields
``(index, Outcome)`` as each one ends, in the order they end.

- ``LocalBackend``: a pool of worker processes on this machine, each trial in a process of its own forked from a
  server that has imported torch once (so a trial starts in milliseconds, and a trial that crashes, even by a
  kill, takes nothing else down). Ctrl-C or SIGTERM stops handing out trials; the running ones checkpoint and
  stop (each trial's loop handles the signal), and ``map`` ends once they have.
- ``RayBackend``: the same, as Ray tasks with one CPU each, on a Ray started for the grid or on the cluster at
  ``address``. Ray is imported only here, and only when this backend is made.
"""

from __future__ import annotations

import multiprocessing as mp
import multiprocessing.connection
import os
import signal
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from dqnlab.config import ConfigError


@dataclass
class Outcome:
    """What one call of ``fn`` gave: its value, or the error it ended with, in words."""

    value: Any = None
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def _child(fn: Callable[[Any], Any], item: Any, conn) -> None:
    try:
        result = ("ok", fn(item))
    except BaseException as err:  # noqa: BLE001 - every failure goes back in words
        tail = traceback.format_exception(err)[-1].strip()
        result = ("error", f"{tail}\n{''.join(traceback.format_exception(err))}")
    try:
        conn.send(result)
    finally:
        conn.close()


class LocalBackend:
    name = "local"

    def __init__(self, workers: int | None = None):
        self.workers = max(1, workers or os.cpu_count() or 1)
        self.stop_requested = False

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple[int, Outcome]]:
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["dqnlab.experiments.trial"])
        pending = list(enumerate(items))[::-1]
        running: dict[Any, tuple[int, mp.process.BaseProcess, Any]] = {}
        old = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}

        def handle(signum, frame):  # noqa: ARG001
            self.stop_requested = True
            if signum == signal.SIGTERM:  # Ctrl-C reaches the workers by itself; a SIGTERM is passed on
                for _, proc, _ in running.values():
                    if proc.pid is not None:
                        os.kill(proc.pid, signal.SIGTERM)

        try:
            for sig in old:
                signal.signal(sig, handle)
        except ValueError:  # not the main thread: no handlers
            old = {}
        try:
            while running or (pending and not self.stop_requested):
                while pending and len(running) < self.workers and not self.stop_requested:
                    index, item = pending.pop()
                    recv, send = ctx.Pipe(duplex=False)
                    proc = ctx.Process(target=_child, args=(fn, item, send), daemon=False)
                    proc.start()
                    send.close()
                    running[proc.sentinel] = (index, proc, recv)
                for sentinel in mp.connection.wait(list(running)):
                    index, proc, recv = running.pop(sentinel)
                    yield index, self._collect(proc, recv)
        finally:
            for sig, handler in old.items():
                signal.signal(sig, handler)
            for _, proc, _ in running.values():  # only on an error of our own: leave no orphans
                proc.kill()
                proc.join()

    @staticmethod
    def _collect(proc, recv) -> Outcome:
        message = None
        try:
            if recv.poll():
                message = recv.recv()
        except (EOFError, OSError):
            message = None
        finally:
            recv.close()
        proc.join()
        if message is None:
            code = proc.exitcode
            how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit status {code}"
            return Outcome(error=f"the worker process died ({how}) before the trial ended")
        kind, payload = message
        return Outcome(value=payload) if kind == "ok" else Outcome(error=payload)


class RayBackend:
    name = "ray"

    def __init__(self, workers: int | None = None, address: str | None = None):
        try:
            import ray
        except ImportError:
            raise ConfigError("--backend ray needs Ray: pip install 'dqnlab[ray]'") from None
        self.ray = ray
        self.workers = workers
        self.address = address
        self.stop_requested = False

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple[int, Outcome]]:
        ray = self.ray
        started = False
        if not ray.is_initialized():
            try:
                if self.address:
                    ray.init(address=self.address, log_to_driver=False)
                else:
                    ray.init(num_cpus=self.workers or os.cpu_count(), include_dashboard=False,
                             log_to_driver=False)
            except (ConnectionError, RuntimeError, ValueError) as err:
                where = f"the Ray cluster at --address {self.address}" if self.address else "a local Ray"
                raise ConfigError(f"--backend ray: could not start or reach {where}: {err}") from None
            started = True
        try:
            task = ray.remote(num_cpus=1, max_retries=0)(fn)  # retries are the grid's, the same for every backend
            refs = {task.remote(item): index for index, item in enumerate(items)}
            try:
                while refs:
                    done, _ = ray.wait(list(refs), num_returns=1)
                    index = refs.pop(done[0])
                    try:
                        yield index, Outcome(value=ray.get(done[0]))
                    except Exception as err:  # noqa: BLE001 - RayTaskError, WorkerCrashedError, ...
                        cause = getattr(err, "cause", None) or err
                        yield index, Outcome(error=f"{type(cause).__name__}: {cause}")
            except KeyboardInterrupt:
                self.stop_requested = True
                for ref in refs:
                    ray.cancel(ref)
        finally:
            if started:
                ray.shutdown()


def make_backend(name: str, workers: int | None = None, address: str | None = None):
    if name == "local":
        if address:
            raise ConfigError("--address is for --backend ray; the local backend runs on this machine")
        return LocalBackend(workers)
    if name == "ray":
        return RayBackend(workers, address)
    raise ConfigError(f"--backend = {name!r}: allowed are 'local', 'ray'")
