"""The plant node's frame handling: a robot node speaking ``hilbench.dbc``.

:class:`CanPlantNode` is transport-free (frames in through :meth:`~CanPlantNode.handle`,
frames out through a ``send`` callable, time from an injectable clock);
:func:`drivers.can.node.serve_can` wires it to a bus and the servo loop.
The node's rules (see ``docs/can.md``):

* **one controller at a time** -- HELLO opens a session for its ``client_id``;
  another client's HELLO gets ERROR ``BUSY`` (unless the holder's heartbeat has
  been silent for the DBC's ``SessionTimeoutMs``: then the dead holder's
  session is closed and the newcomer takes the robot); BYE frees it;
* **lockstep** -- STEP advances the plant one lockstep period and answers with
  the STATE frames of that step (``Status_Step`` echoes ``Step_Seq``);
* **heartbeat** -- without CTRL_HEARTBEAT from the holder for the DBC's
  ``ConsumerTimeoutMs`` (wall clock in real time; plant time, checked at each
  STEP, in lockstep) the robot is stopped (category 2, as the session's
  watchdog), the status bits show ``WATCHDOG_STOP`` and the stop reason
  ``HEARTBEAT``; it moves again only after ENABLE;
* **bad frames** -- a frame the DBC refuses (length, range, code, extended or
  remote) or a command the session refuses (not enabled, stale seq, not
  finite) gets an ERROR frame and is counted; it is never applied and never
  stops the node. Unknown IDs (other devices' traffic) are counted and ignored;
* **end-to-end protection** of the motion frames (COMMAND, ALTER, STEP, ENABLE;
  :mod:`drivers.can.e2e`): a frame whose CRC is not the session's (another node,
  another session, a corrupted frame) is refused with ERROR ``BAD_CRC``, one
  whose rolling counter repeats or jumps with ``BAD_COUNTER``; neither moves the
  robot or the counter's reference. The session key is drawn at each HELLO and
  sent in HELLO_ACK;
* **rolling counter** of CTRL_HEARTBEAT: a skipped or repeated counter is
  counted (``Node_CounterErrors``).
"""

from __future__ import annotations

import secrets
import time
from collections.abc import Callable

import can

from hil_bench.errors import BusyError, ConfigError, LifecycleError, LimitError, ProtocolError
from hil_bench.server.core import PlantServerCore, SessionOptions
from hil_bench.server.sample import PlantSample
from hil_bench.server.session import ServoSession
from hil_bench.types import RobotStatus

from .codec import (
    CounterCheck,
    FrameError,
    RollingCounter,
    UnknownFrameError,
    consumer_timeout_s,
    cycle_time_s,
    decode,
    encode,
    frame_id,
    protocol_version,
    session_timeout_s,
)
from .e2e import CounterWindow, E2eSession
from .messages import (
    Alter,
    CanMessage,
    Enable,
    ErrorCode,
    ErrorFrame,
    Heartbeat,
    Hello,
    HelloAck,
    HelloMode,
    NodeMode,
    NodeStatus,
    Step,
    Stop,
    StopReason,
    VelocityCommand,
)
from .report import SEQ_MODULUS, state_frames, stop_reason_code, unwrap

__all__ = ["CanPlantNode", "client_name"]

_NO_SEQ = 65535
_STEP_MODULUS = 256  # Step_Seq is 8 bits
SEQ_WINDOW = 16
"""Motion commands whose seq runs more than this ahead of the last accepted are refused."""


class CanPlantNode:
    """Frame handling of the plant node (transport-free: frames in, ``send`` out).

    Args:
        core: the robot (one session at a time).
        send: puts one frame on the bus (thread-safe).
        clock: wall-clock seconds (monotonic) for the real-time heartbeat, injectable.
        draw_key: the session key of a new session, 0..255 (default: 8 random bits).
    """

    def __init__(
        self,
        core: PlantServerCore,
        send: Callable[[can.Message], None],
        clock: Callable[[], float] = time.monotonic,
        draw_key: Callable[[], int] = lambda: secrets.randbits(8),
    ) -> None:
        self.core = core
        self._send = send
        self._clock = clock
        self._draw_key = draw_key
        #: the holder's E2E identity (None before the first session)
        self.e2e: E2eSession | None = None
        self._e2e_counters = CounterWindow()
        self.consumer_timeout_s = consumer_timeout_s()
        self.session_timeout_s = session_timeout_s()
        self.status_period_s = cycle_time_s(NodeStatus) or 0.1
        self.holder_id: int | None = None
        #: frames the DBC or the session refused (each got an ERROR frame)
        self.bad_frames = 0
        #: frames with IDs the DBC does not define, or not meant for the node
        self.ignored = 0
        self.counters = CounterCheck()
        self.heartbeat_lost = False
        self._cause: StopReason | None = None
        self._last_seq: int | None = None
        self._last_step: int | None = None
        self._last_hb_s = 0.0
        self._last_hb_plant_s = 0.0
        self._state_counter = RollingCounter()
        self._status_counter = RollingCounter()
        self._next_status_s = 0.0

    # -- frames in -------------------------------------------------------------------------
    def handle(self, frame: can.Message) -> None:
        """Act on one received frame; never raises for anything a frame contains."""
        try:
            msg = decode(frame)
        except UnknownFrameError:
            self.ignored += 1
            return
        except FrameError as exc:
            self._refuse(self.holder_id or 0, exc.code, exc.frame_id)
            return
        with self.core.lock:
            self._dispatch(msg, frame)

    def _dispatch(self, msg: CanMessage, frame: can.Message) -> None:
        fid = frame_id(type(msg))
        if isinstance(msg, VelocityCommand | Alter):
            self._motion(msg, fid, frame)
        elif isinstance(msg, Heartbeat):
            self.counters.check(fid, msg.counter)
            if msg.client_id == self.holder_id:
                self._last_hb_s = self._clock()
                session = self._session()
                self._last_hb_plant_s = session.plant.time_s if session else 0.0
                self.heartbeat_lost = False
        elif isinstance(msg, Step):
            self._step(msg, fid, frame)
        elif isinstance(msg, Hello):
            self._hello(msg, fid, frame)
        elif isinstance(msg, Enable):
            self._enable(msg, fid, frame)
        elif isinstance(msg, Stop):
            session = self._session()
            if session is not None:
                session.disable(f"STOP frame from node {msg.client_id} (reason {msg.reason})")
                self._cause = StopReason.STOP_FRAME
            self.send_status()
        else:  # a frame another plant node would send: not for us
            self.ignored += 1

    def _new_key(self) -> int:
        """A session key, 1..255, not the previous session's (so its frames fail)."""
        previous = self.e2e.key if self.e2e is not None else 0
        for _ in range(64):
            key = self._draw_key() & 0xFF
            if key not in (0, previous):
                return key
        return previous % 255 + 1  # a draw that keeps failing (an injected one in a test)

    def _session(self) -> ServoSession | None:
        if self.holder_id is None:
            return None
        if self.core.holder != client_name(self.holder_id):  # closed by the server itself
            self.holder_id = None
            return None
        return self.core.session(client_name(self.holder_id))

    def _genuine(
        self, frame: can.Message, fid: int, counter: int, ref_seq: int, epoch: int = 0
    ) -> bool:
        """The E2E check of a motion frame against the holder's session at the frame's
        sequence ``epoch`` (refused: ERROR).

        The caller moves the counter's reference (``_e2e_counters.accept``) once it takes
        the frame, so a frame refused for its seq does not throw the holder's stream off.
        """
        e2e, holder = self.e2e, self.holder_id or 0
        if e2e is None or not e2e.verify(frame, epoch):
            self._refuse(holder, ErrorCode.BAD_CRC, fid, ref_seq)
            return False
        if not self._e2e_counters.accepts(fid, counter):
            self._refuse(holder, ErrorCode.BAD_COUNTER, fid, ref_seq)
            return False
        return True

    def _motion(self, msg: VelocityCommand | Alter, fid: int, frame: can.Message) -> None:
        session = self._session()
        if session is None:
            self._refuse(0, ErrorCode.NO_SESSION, fid, msg.seq)
            return
        # the command number, unwrapped next to the last one taken (a session's numbers
        # start below 1024), gives the epoch the CRC was computed at
        full = msg.seq if self._last_seq is None else unwrap(msg.seq, self._last_seq, SEQ_MODULUS)
        if not self._genuine(frame, fid, msg.counter, msg.seq, full // SEQ_MODULUS):
            return
        holder = self.holder_id or 0
        if self._last_seq is not None and full - self._last_seq > SEQ_WINDOW:
            # a motion frame whose seq runs far ahead of the holder's: not the holder's
            # next command (a second node's, or a lost stream); refused, never applied
            self._refuse(holder, ErrorCode.SEQ_JUMP, fid, msg.seq)
            return
        if self._last_seq is not None and full <= self._last_seq:
            # stale: a replay, or a frame out of order; the counter's reference stays
            self._refuse(holder, ErrorCode.STALE_SEQ, fid, msg.seq)
            return
        # genuine and fresh: the counter's new reference, whatever the session says of it
        # (a command refused because the robot is disabled still advanced the stream)
        self._e2e_counters.accept(fid, msg.counter)
        self._last_seq = full
        try:
            if isinstance(msg, VelocityCommand):
                session.set_velocity(full, (msg.vx_mm_s, msg.vy_mm_s, msg.vz_mm_s))
            else:
                session.set_alter(full, (msg.dx_mm, msg.dy_mm, msg.dz_mm))
        except LifecycleError:
            self._refuse(holder, ErrorCode.NOT_ENABLED, fid, msg.seq)
        except LimitError:
            self._refuse(holder, ErrorCode.BAD_VALUE, fid, msg.seq)
        except ProtocolError:
            self._refuse(holder, ErrorCode.STALE_SEQ, fid, msg.seq)

    def _step(self, msg: Step, fid: int, frame: can.Message) -> None:
        if msg.client_id != self.holder_id:
            self._refuse(msg.client_id, ErrorCode.NOT_HOLDER, fid, msg.seq)
            return
        session = self._session()
        period_s = self.core.options.period_s
        if session is None or not self.core.options.lockstep or period_s is None:
            self._refuse(msg.client_id, ErrorCode.BAD_CONFIG, fid, msg.seq)
            return
        last = self._last_step
        full = msg.seq if last is None else unwrap(msg.seq, last, _STEP_MODULUS)
        if not self._genuine(frame, fid, msg.counter, msg.seq, full // _STEP_MODULUS):
            return
        if last is not None and not last < full <= last + SEQ_WINDOW:
            self._refuse(msg.client_id, ErrorCode.STALE_SEQ, fid, msg.seq)  # a replayed STEP
            return
        self._e2e_counters.accept(fid, msg.counter)
        self._last_step = full
        silent_s = session.plant.time_s - self._last_hb_plant_s
        if session.enabled and silent_s > self.consumer_timeout_s + 1e-9:
            self._heartbeat_stop(session, silent_s)
        session.advance(period_s)
        self.publish_state(session.sample(), step=msg.seq)

    def _hello(self, msg: Hello, fid: int, frame: can.Message) -> None:
        cid = msg.client_id
        if msg.mode is HelloMode.BYE:
            if cid == self.holder_id:  # only the holder's own BYE (its session's CRC) counts
                if not self._genuine(frame, fid, msg.counter, _NO_SEQ):
                    return
                self.core.close_session(client_name(cid))
                self.holder_id = None
            self.send_status()
            return
        if msg.version != protocol_version():  # another frame layout: nothing would decode right
            self._refuse(cid, ErrorCode.BAD_CONFIG, fid)
            return
        if not E2eSession(cid, 0).verify(frame):  # before a session: key 0, corruption only
            self._refuse(cid, ErrorCode.BAD_CRC, fid)
            return
        holder = self.holder_id
        stale = self._holder_silent_s() > self.session_timeout_s
        if holder is not None and stale:  # a dead holder's session may be taken over
            self.core.close_session(client_name(holder))
            self.holder_id = None
        elif holder is not None:  # alive, even under the holder's own id: refused (a spoof)
            self.core.refused_sessions += 1
            self._refuse(cid, ErrorCode.BUSY, fid)
            return
        lockstep = msg.mode is HelloMode.LOCKSTEP
        options = SessionOptions(
            lockstep=lockstep, period_s=msg.period_us / 1e6 if lockstep else None
        )
        try:
            session = self.core.open_session(client_name(cid), options)
        except BusyError:
            self._refuse(cid, ErrorCode.BUSY, fid)
            return
        except ConfigError:
            self._refuse(cid, ErrorCode.BAD_CONFIG, fid)
            return
        self.holder_id = cid
        self.e2e = E2eSession(cid, self._new_key())
        self._e2e_counters.reset()
        self._e2e_counters.accept(fid, msg.counter)  # the BYE must follow this HELLO
        self._last_seq = None
        self._last_step = None
        self._cause = None
        self.heartbeat_lost = False
        self.counters.reset()
        self._last_hb_s, self._last_hb_plant_s = self._clock(), session.plant.time_s
        self._emit(
            HelloAck(
                client_id=cid,
                version=protocol_version(),
                servo_period_us=round(self.core.servo_period_s * 1e6),
                watchdog_ms=min(65535, round(session.watchdog_s * 1e3)),
                lockstep=lockstep,
                session_key=self.e2e.key,
            )
        )
        if lockstep:  # the state before the first step; real time: the servo loop publishes
            self.publish_state(session.sample(), step=0)
        self.send_status()

    def _enable(self, msg: Enable, fid: int, frame: can.Message) -> None:
        session = self._session()
        if session is None or msg.client_id != self.holder_id:
            code = ErrorCode.NO_SESSION if session is None else ErrorCode.NOT_HOLDER
            self._refuse(msg.client_id, code, fid)
            return
        if not self._genuine(frame, fid, msg.counter, _NO_SEQ):
            return
        self._e2e_counters.accept(fid, msg.counter)
        if msg.on:
            session.enable()
            self._cause = None
            self.heartbeat_lost = False
            self._last_hb_s, self._last_hb_plant_s = self._clock(), session.plant.time_s
        else:
            session.disable("disabled by the controller")
            self._cause = None
        self.send_status()

    # -- time ------------------------------------------------------------------------------
    def tick(self) -> None:
        """Real-time heartbeat check and the cyclic NODE_STATUS (call often, e.g. every 5 ms)."""
        now = self._clock()
        with self.core.lock:
            session = self.core.realtime_session
            if session is not None and self.holder_id is not None:
                silent_s = now - self._last_hb_s
                if silent_s > self.consumer_timeout_s and not self.heartbeat_lost:
                    self._heartbeat_stop(session, silent_s)
        if now >= self._next_status_s:
            self._next_status_s = now + self.status_period_s
            self.send_status()

    def _holder_silent_s(self) -> float:
        return self._clock() - self._last_hb_s

    def _heartbeat_stop(self, session: ServoSession, silent_s: float) -> None:
        self.heartbeat_lost = True
        if session.enabled:
            session.disable(
                f"heartbeat lost: no CTRL_HEARTBEAT from controller {self.holder_id} for "
                f"{silent_s * 1e3:.0f} ms (ConsumerTimeoutMs {self.consumer_timeout_s * 1e3:.0f}"
                " from the DBC)"
            )
            self._cause = StopReason.HEARTBEAT
        self.send_status()

    # -- frames out ------------------------------------------------------------------------
    def publish_state(self, state: PlantSample, step: int = 0) -> None:
        """Send the five STATE frames of ``state`` (the servo loop's publish callback)."""
        heartbeat = self._cause is StopReason.HEARTBEAT
        code = stop_reason_code(state.stop_reason, heartbeat, self._cause is StopReason.STOP_FRAME)
        extra = RobotStatus.WATCHDOG_STOP if heartbeat and state.stop_reason else RobotStatus.NONE
        counter = self._state_counter.next()
        for part in state_frames(
            state, counter=counter, step=step, stop_reason=code, extra_status=extra
        ):
            self._emit(part)

    def send_status(self) -> None:
        """Send NODE_STATUS now."""
        session = self._session() if self.holder_id is not None else None
        mode = NodeMode.IDLE
        if session is not None:
            mode = NodeMode.LOCKSTEP if self.core.options.lockstep else NodeMode.REALTIME
        reason = session.stop_reason if session is not None else ""
        self._emit(
            NodeStatus(
                holder=self.holder_id or 0,
                mode=mode,
                enabled=bool(session is not None and session.enabled),
                heartbeat_lost=self.heartbeat_lost,
                stop_reason=stop_reason_code(
                    reason,
                    self._cause is StopReason.HEARTBEAT,
                    self._cause is StopReason.STOP_FRAME,
                ),
                bad_frames=min(self.bad_frames, 65535),
                counter_errors=min(self.counters.errors, 65535),
                refused=min(self.core.refused_sessions, 255),
                counter=self._status_counter.next(),
            )
        )

    def _refuse(self, client_id: int, code: ErrorCode, ref_id: int, ref_seq: int = _NO_SEQ) -> None:
        self.bad_frames += 1
        self._emit(
            ErrorFrame(
                client_id=client_id,
                code=code,
                ref_id=min(ref_id, 2047),
                ref_seq=ref_seq,
                count=min(self.bad_frames, 65535),
            )
        )

    def _emit(self, msg: CanMessage) -> None:
        self._send(encode(msg))


def client_name(client_id: int) -> str:
    """The session holder's name in :class:`PlantServerCore` for a CAN client id."""
    return f"can-client-{client_id}"
