"""Render a plant's frames in a child process, off the caller's locks and its GIL.

PyBullet's TinyRenderer holds the GIL while it draws (7-25 ms a frame here): a
thread that renders would stall every other thread of a plant server -- the servo
cycle and the command handlers -- for that long. :class:`RenderProcess` keeps a
render-only copy of the plant (the same :class:`PlantConfig`: robot, markers,
target, camera) in a child process. The caller takes a :class:`SceneSnapshot` of
its own plant (microseconds, under its lock), hands it over with :meth:`submit`,
and gets the frame back through ``on_frame`` (called from a receiver thread) once
it is drawn. The child draws exactly what the parent's plant would have drawn at
the snapshot: the same scene, the same renderer, the same joints.

Two kinds of request:

* ``keep=True`` (a frame someone waits for, as a lockstep client for the frame of
  its step): queued, never dropped;
* ``keep=False`` (a periodic frame in real time): while the child is busy, a newer
  periodic request replaces an older one that has not started, so the stream
  carries the newest state rather than falling behind.

The child runs at a lower priority (``nice`` +10): when the CPUs are short, the
frame rate gives way, not the servo cycle or the command handlers. Under a server
that runs ``SCHED_FIFO`` (``hil-bench plant --fifo-priority``) the child and the
receiver thread go back to normal scheduling first.

A child that fails or exits is counted in :attr:`RenderProcess.errors` and later
requests are dropped (counted too); nothing is raised into the caller's thread.

The pixels do not go through the pipe: the child draws into a mapping both processes
share (a file in ``/dev/shm``, its memory reserved when it is made and its name
unlinked as soon as the child has mapped it, before the child builds its plant, so
nothing is left behind whichever side dies after that) and sends only the capture time. Pickling an
894 kB frame through the pipe held the parent's GIL 3-4 ms a frame, in which the
server's command handlers could not run (issue 17). ``on_frame`` therefore gets a
read-only view of that mapping, valid only during the call: a consumer that keeps
a frame copies it. The next frame is drawn only after ``on_frame`` returns.
"""

from __future__ import annotations

import contextlib
import mmap
import multiprocessing
import os
import tempfile
import threading
from collections import deque
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from hil_bench.errors import ConfigError
from hil_bench.plant.config import PlantConfig
from hil_bench.plant.plant import SceneSnapshot
from hil_bench.scheduling import normally_scheduled, share_the_cpu
from hil_bench.types import FrameU8

__all__ = ["FrameCallback", "RenderProcess"]

#: called with (capture time s, frame (H, W, 3) uint8) for every frame drawn; the frame
#: is a read-only view valid only during the call
FrameCallback = Callable[[float, FrameU8], None]

_START_TIMEOUT_S = 60.0  # imports and the URDF in a fresh interpreter


#: the child's niceness above its parent's: the picture gives way to the command path
RENDER_NICENESS = 10


def _frame_shape(config: PlantConfig) -> tuple[int, int, int]:
    """The camera's (H, W, 3) frame shape."""
    return config.camera.height_px, config.camera.width_px, 3


def _frame_file(nbytes: int) -> str:
    """A new file of ``nbytes`` with its memory reserved now (so a full ``/dev/shm`` is a
    ConfigError here, not a SIGBUS in the child's first frame): in ``/dev/shm`` where
    there is one and room, else in the temporary directory."""
    failures: list[str] = []
    for directory in dict.fromkeys(["/dev/shm" if os.path.isdir("/dev/shm") else None, None]):
        try:
            fd, path = tempfile.mkstemp(prefix="hil-bench-frame-", dir=directory)
        except OSError as exc:
            failures.append(f"{directory or tempfile.gettempdir()}: {exc.strerror}")
            continue
        try:
            reserve = getattr(os, "posix_fallocate", None)
            if reserve is not None:
                reserve(fd, 0, nbytes)
            else:  # (no posix_fallocate: the file is sparse)
                os.ftruncate(fd, nbytes)
        except OSError as exc:
            os.close(fd)
            os.unlink(path)
            failures.append(f"{path}: {exc.strerror}")
            continue
        os.close(fd)
        return path
    raise ConfigError(f"no room for the camera's frame ({nbytes} bytes): {'; '.join(failures)}")


def _map(path: str, nbytes: int, *, writable: bool = True) -> mmap.mmap:
    """``path``'s first ``nbytes`` mapped (shared with every process that maps it)."""
    fd = os.open(path, os.O_RDWR if writable else os.O_RDONLY)
    try:
        return mmap.mmap(fd, nbytes, access=mmap.ACCESS_WRITE if writable else mmap.ACCESS_READ)
    finally:
        os.close(fd)


def _child(conn: Connection, config: PlantConfig, frame_path: str) -> None:
    """The child's loop: build the render-only plant, then draw each snapshot sent
    into the shared frame and say its capture time."""
    from hil_bench.plant.plant import Plant

    with contextlib.suppress(OSError, AttributeError):  # (not on every platform)
        os.nice(RENDER_NICENESS)

    shape = _frame_shape(config)
    shared = _map(frame_path, int(np.prod(shape)))
    frame_out = np.ndarray(shape, dtype=np.uint8, buffer=shared)
    conn.send(("mapped", None))  # (the parent unlinks the file's name now)
    plant = Plant(config)
    import cv2  # noqa: F401 (loaded before "ready": the first frame does not pay for it)

    try:
        conn.send(("ready", None))
        while True:
            snapshot = conn.recv()
            if snapshot is None:
                return
            plant.show(snapshot)
            np.copyto(frame_out, plant.render_frame())
            conn.send(snapshot.time_s)
    except (EOFError, OSError, KeyboardInterrupt):
        return
    finally:
        plant.close()
        del frame_out
        shared.close()


class RenderProcess:
    """A child process that renders :class:`SceneSnapshot` s of one plant configuration.

    Args:
        config: the plant's configuration (the child builds its own plant from it;
            ``gui`` is turned off there).
        on_frame: receives every frame drawn, from the receiver thread.
        on_failure: told, once and in one line, when the child fails or exits
            unasked (from the receiver thread).

    Raises:
        ConfigError: the child did not start (its error is named).
    """

    def __init__(
        self,
        config: PlantConfig,
        on_frame: FrameCallback,
        on_failure: Callable[[str], None] | None = None,
    ) -> None:
        import dataclasses

        self._on_frame = on_frame
        self._on_failure = on_failure
        context = multiprocessing.get_context("spawn")  # no fork of a threaded server
        shape = _frame_shape(config)
        frame_path = _frame_file(int(np.prod(shape)))
        unlinked = False
        try:
            self._shared = _map(frame_path, int(np.prod(shape)), writable=False)
            #: the frame handed to ``on_frame`` (read-only: the mapping is)
            self._frame: FrameU8 = np.ndarray(shape, dtype=np.uint8, buffer=self._shared)
            self._conn, child_conn = context.Pipe(duplex=True)
            self._process = context.Process(
                target=_child,
                args=(child_conn, dataclasses.replace(config, gui=False), frame_path),
                name="hil-bench render",
                daemon=True,
            )
            with normally_scheduled():  # (under a FIFO server: the child starts normal)
                self._process.start()
            child_conn.close()
            try:
                self._expect("mapped")
                os.unlink(frame_path)  # both have it mapped: the name is no longer needed
                unlinked = True
                self._expect("ready")
            except BaseException:
                if self._process.is_alive():
                    self._process.kill()
                    self._process.join(5.0)
                self._conn.close()
                raise
        finally:
            if not unlinked:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(frame_path)
        self._lock = threading.Lock()
        self._queue: deque[tuple[SceneSnapshot, bool]] = deque()
        self._busy = False
        self._closed = False
        #: frames drawn; requests replaced by a newer one before they started; failures
        self.rendered = 0
        self.replaced = 0
        self.errors = 0
        self._receiver = threading.Thread(
            target=self._receive, name="hil-bench render receiver", daemon=True
        )
        self._receiver.start()

    def _expect(self, what: str) -> None:
        """Wait for the child's start-up message ``what``; ConfigError if it does not come."""
        if not self._conn.poll(_START_TIMEOUT_S):
            raise ConfigError(f"the render process did not start in {_START_TIMEOUT_S:.0f} s")
        try:
            said = self._conn.recv()
        except (EOFError, OSError):
            self._process.join(5.0)
            raise ConfigError(
                "the render process exited while starting (exit code "
                f"{self._process.exitcode}; a script that starts a camera server "
                'needs an if __name__ == "__main__": guard)'
            ) from None
        if said != (what, None):
            raise ConfigError(f"the render process said {said!r} while starting, not {what!r}")

    def submit(self, snapshot: SceneSnapshot, *, keep: bool = False) -> None:
        """Ask for the frame of ``snapshot`` (returns at once; see the module docstring)."""
        with self._lock:
            if self._closed:
                self.errors += 1
                return
            if not keep:  # older periodic requests not yet started give way
                waiting = len(self._queue)
                self._queue = deque(item for item in self._queue if item[1])
                self.replaced += waiting - len(self._queue)
            self._queue.append((snapshot, keep))
            self._send_next_locked()

    def _send_next_locked(self) -> None:
        if self._busy or not self._queue:
            return
        snapshot, _ = self._queue.popleft()
        try:
            self._conn.send(snapshot)
        except (OSError, ValueError):
            self._fail_locked()
            return
        self._busy = True

    def _fail_locked(self) -> None:
        self.errors += 1 + len(self._queue)
        self._queue.clear()
        self._closed = True

    def _receive(self) -> None:
        share_the_cpu()  # (sending frames gives way to the command path too)
        while True:
            try:
                time_s = self._conn.recv()
            except (EOFError, OSError, ValueError):
                with self._lock:
                    failed = not self._closed
                    if failed:
                        self._fail_locked()
                if failed and self._on_failure is not None:
                    self._process.join(1.0)
                    self._on_failure(
                        f"the render process ended (exit code {self._process.exitcode}); "
                        "no more frames"
                    )
                return
            with self._lock:
                self.rendered += 1
            try:
                self._on_frame(time_s, self._frame)
            except Exception:  # the frame's consumer failed: the renderer goes on
                with self._lock:
                    self.errors += 1
            with self._lock:
                self._busy = False
                if not self._closed:
                    self._send_next_locked()

    @property
    def alive(self) -> bool:
        """Whether the child is running and taking requests."""
        return not self._closed and self._process.is_alive()

    def close(self, timeout_s: float = 5.0) -> None:
        """Stop the child (the frame it is drawing is dropped). Idempotent."""
        with self._lock:
            was_closed, self._closed = self._closed, True
            self._queue.clear()
        if not was_closed:
            with contextlib.suppress(OSError, ValueError):
                self._conn.send(None)
        self._process.join(timeout_s)
        if self._process.is_alive():
            self._process.kill()
            self._process.join(timeout_s)
        self._receiver.join(timeout_s)  # it sees the child's end close
        self._conn.close()  # (the frame's mapping goes with the last view of it)

    def __enter__(self) -> RenderProcess:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
