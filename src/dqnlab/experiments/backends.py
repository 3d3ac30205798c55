"""Where trials run. A backend has one method, ``map(fn, items)``: it runs ``fn(item)`` for every item and yields
``(index, Outcome)`` as each one ends, in the order they end.

- ``LocalBackend``: a pool of worker processes on this machine, each trial (or population of trials) in a
  process of its own forked from a server that has imported torch and the population code once (so a trial
  starts in milliseconds, and a trial that crashes, even by a kill, takes nothing else down). Each worker runs
  in a process group of its own, so a terminal's Ctrl-C reaches only this process, which passes SIGINT /
  SIGTERM on to every running trial (through a shared value each worker watches, so a trial that is still
  starting gets it once its loop handles signals): Ctrl-C in a terminal and a ``kill -INT`` of this process
  alone do the same. It stops handing out trials; the running ones checkpoint and stop, and ``map`` ends once
  they have. A second signal is sent to the workers at once: their trials stop without a new checkpoint. A
  worker whose grid process is gone (killed outright) stops its trial with a checkpoint, as on SIGTERM.
  ``map(..., tick=f)`` calls ``f()`` every ``tick_s`` seconds while it waits (progress lines).
- ``RayBackend``: the same, as Ray tasks with one CPU each (a population is one task), on a Ray started for
  the grid or on the cluster at ``address``. Ray is imported only here, and only when this backend is made.
"""

from __future__ import annotations

import contextlib
import itertools
import multiprocessing as mp
import multiprocessing.connection
import os
import signal
import threading
import time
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
    interrupted: bool = False  # stopped by a signal before it could checkpoint and return (no value)

    @property
    def ok(self) -> bool:
        return self.error is None


def _running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


def _pass_on_stop(stop, grid_pid: int) -> None:
    """In a worker: once the grid's process asks to stop (``stop.value``, a signal number), or is gone (killed,
    or its terminal closed: then as SIGTERM), send that signal to this process, as soon as the trial has put its
    own handler in place (a signal that came while the trial started, before the loop handles signals, would
    otherwise end it without a checkpoint, or be lost)."""
    initial = signal.getsignal(signal.SIGINT)

    def watch() -> None:
        for checks in itertools.count():
            if stop.value or (checks % 20 == 0 and not _running(grid_pid)):  # the grid's process: once a second
                break
            time.sleep(0.05)
        while signal.getsignal(signal.SIGINT) == initial:  # the loop has not installed its handler (yet)
            time.sleep(0.01)
        os.kill(os.getpid(), stop.value or signal.SIGTERM)

    threading.Thread(target=watch, daemon=True, name="dqnlab-stop").start()


def _child(fn: Callable[[Any], Any], item: Any, conn, stop, grid_pid: int) -> None:
    with contextlib.suppress(OSError):  # out of the terminal's group: a Ctrl-C reaches the parent only,
        os.setpgid(0, 0)  # which passes it on once
    _pass_on_stop(stop, grid_pid)
    try:
        result = ("ok", fn(item))
    except KeyboardInterrupt:  # a second signal: stopped at once
        result = ("interrupted", "stopped at once by a second signal")
    except BaseException as err:  # noqa: BLE001 - every failure goes back in words
        tail = traceback.format_exception(err)[-1].strip()
        result = ("error", f"{tail}\n{''.join(traceback.format_exception(err))}")
    try:
        conn.send(result)
    except BrokenPipeError:  # the grid's process is gone: the trial's files are its record
        pass
    finally:
        conn.close()


class LocalBackend:
    name = "local"

    def __init__(self, workers: int | None = None):
        self.workers = max(1, workers or os.cpu_count() or 1)
        self.stop_requested = False

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any], *, tick: Callable[[], None] | None = None,
            tick_s: float = 1.0) -> Iterator[tuple[int, Outcome]]:
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["dqnlab.experiments.trial", "dqnlab.population.loop",
                                    "dqnlab.population.stacked"])
        pending = list(enumerate(items))[::-1]
        running: dict[Any, tuple[int, mp.process.BaseProcess, Any]] = {}
        old = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}

        stop = ctx.Value("i", 0, lock=False)  # the signal every worker is to pass to its trial (0: none yet)

        def handle(signum, frame):  # noqa: ARG001
            if not self.stop_requested:  # the workers (in groups of their own) stop with a checkpoint
                self.stop_requested = True
                stop.value = signum
                return
            for _, proc, _ in running.values():  # a second signal: passed on, the trials stop at once
                if proc.pid is not None:
                    with contextlib.suppress(ProcessLookupError):
                        os.kill(proc.pid, signum)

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
                    proc = ctx.Process(target=_child, args=(fn, item, send, stop, os.getpid()), daemon=False)
                    proc.start()
                    send.close()
                    running[proc.sentinel] = (index, proc, recv)
                ended = mp.connection.wait(list(running), timeout=tick_s if tick is not None else None)
                for sentinel in ended:
                    index, proc, recv = running.pop(sentinel)
                    yield index, self._collect(proc, recv)
                if tick is not None and running:
                    tick()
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
        if kind == "interrupted":
            return Outcome(error=payload, interrupted=True)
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

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any], *, tick: Callable[[], None] | None = None,
            tick_s: float = 1.0) -> Iterator[tuple[int, Outcome]]:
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
                    done, _ = ray.wait(list(refs), num_returns=1, timeout=tick_s if tick is not None else None)
                    if not done:
                        tick()
                        continue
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
