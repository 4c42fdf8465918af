"""The controller's CAN driver: ``can://interface/channel`` behind the driver interface.

Lifecycle over the bus (``hilbench.dbc``; see ``docs/can.md``):

* ``configure`` -- HELLO (lockstep with the period, or real time) and wait for
  HELLO_ACK (ERROR ``BUSY`` -> :class:`BusyError`) and the first complete state;
* ``activate`` / ``deactivate`` -- ENABLE on / off, each confirmed by NODE_STATUS;
* ``write`` -- one COMMAND frame (velocity mm/s, seq modulo 1024, rolling counter,
  E2E CRC with the session key from HELLO_ACK; :mod:`drivers.can.e2e`);
* ``advance`` -- one CTRL_HEARTBEAT every tick; lockstep: then STEP, and wait
  (``timeout_s``, else :class:`LinkTimeoutError`) for the five STATE frames of that step;
* ``read`` -- lockstep: the state of the last step; real time: the newest
  complete state received (blocking only for the first, or up to
  ``fresh_wait_s`` for one newer than the last read);
* ``close`` -- HELLO BYE.

A bus that cannot be opened, a failed send or a dead receiver is a :class:`LinkError`,
a node silent past ``timeout_s`` a :class:`LinkTimeoutError` (naming ``interface/channel``).

A receiver thread stamps each frame's arrival (``time.perf_counter``);
:class:`~drivers.can.inbox.NodeInbox` pumps and sorts the frames and does the
waiting. The
**command-to-application latency** of a command is the arrival time of the
first STATE_APPLIED frame reporting it applied minus the time its COMMAND was
sent: :attr:`CanDriver.last_latency_s` is the newest latency resolved since the
previous read (None if none), :attr:`CanDriver.latencies_s` all of them.
ERROR frames addressed to this client are kept in :attr:`CanDriver.node_errors`;
counter errors of the STATE frames in :attr:`CanDriver.counter_errors`. An ERROR
refusing one of this controller's own COMMAND or STEP frames (its seq among the
last sent: ``BAD_COUNTER``, ``SEQ_JUMP``, ``STALE_SEQ``,
``BAD_VALUE``, ``NO_SESSION``) ends the run at the next read or step with a
:class:`ProtocolError` naming it; ``NOT_ENABLED`` is left to the robot's status
(the supervisor's rules). Refusals of frames it did not send (another node's
injections) are counted in :attr:`CanDriver.other_refusals`, and the run goes on.
"""

from __future__ import annotations

import math
import os
import time
from collections import deque
from pathlib import Path
from typing import Any

from hil_bench.errors import ConfigError, LinkTimeoutError, ProtocolError

from ..base import Driver
from ..context import DriverContext, check_time_mode
from ..types import Command, Observation
from ..uri import DriverSpec
from .bus import CanLink, open_bus
from .codec import (
    CounterCheck,
    RollingCounter,
    consumer_timeout_s,
    encode,
    frame_id,
    protocol_version,
)
from .e2e import E2eSession
from .inbox import NodeInbox
from .messages import (
    Enable,
    ErrorCode,
    ErrorFrame,
    Heartbeat,
    Hello,
    HelloMode,
    NodeStatus,
    Step,
    VelocityCommand,
)
from .report import SEQ_MODULUS, CanState

__all__ = ["CanDriver"]

_V_MAX_MM_S = 4000.0  # the DBC's Cmd_V* range
_RECENT = 4  # sent seqs kept to tell this controller's refused frames from others'
# (not BAD_CRC: this driver's frames carry the right CRC by construction, and CAN's own
# CRC-15 catches the bus's errors; a BAD_CRC naming one of its seqs is another node's)
_OWN_REFUSALS = frozenset(
    {
        ErrorCode.BAD_COUNTER,
        ErrorCode.SEQ_JUMP,
        ErrorCode.STALE_SEQ,
        ErrorCode.BAD_VALUE,
        ErrorCode.NO_SESSION,
    }
)
_OPTIONS = ("bitrate", "client_id", "timeout_s", "time_mode", "log", "fresh_wait_s", "period_s")


class CanDriver(Driver):
    """The plant node on a CAN bus.

    Args:
        interface, channel, bitrate: the python-can bus (``virtual``/``remote``/``socketcan``).
        base_dir: folder a relative ``log_path`` is relative to.
        time_mode: ``"lockstep"`` or ``"realtime"``.
        period_s: the lockstep period, s.
        client_id: this controller's id on the bus, 1..255 (default: from the process id).
        timeout_s: longest wait for any reply, s.
        log_path: record this side's bus traffic (``.blf``/``.asc``).
        fresh_wait_s: real time: how long ``read`` waits for a state newer than the last, s.
    """

    name = "can"

    def __init__(
        self,
        interface: str = "virtual",
        channel: str = "hilbench",
        *,
        bitrate: int | None = None,
        base_dir: Path | None = None,
        time_mode: str | None = None,
        period_s: float | None = None,
        client_id: int | None = None,
        timeout_s: float = 2.0,
        log_path: str | Path | None = None,
        fresh_wait_s: float = 0.0,
    ) -> None:
        super().__init__()
        mode = time_mode or "lockstep"
        check_time_mode(mode)
        period = period_s or 0.02
        cid = client_id if client_id is not None else os.getpid() % 255 + 1
        if not 1 <= cid <= 255:
            raise ConfigError(f"client_id = {cid}: must be 1..255")
        if not (math.isfinite(timeout_s) and timeout_s > 0 and period > 0):
            raise ConfigError(f"timeout_s = {timeout_s}, period_s = {period}: must be > 0")
        if log_path is not None and base_dir is not None and not Path(log_path).is_absolute():
            log_path = base_dir / log_path
        self.interface, self.channel, self.bitrate = interface, channel, bitrate
        self.time_mode, self.period_s, self.client_id = mode, float(period), cid
        self.timeout_s, self.fresh_wait_s, self.log_path = timeout_s, fresh_wait_s, log_path
        self._link: CanLink | None = None
        self._inbox = NodeInbox(cid, timeout_s, self.name, f"{interface}/{channel}")
        #: real time: longest silence of the node's STATE frames, s (the DBC's consumer
        #: timeout, the same rule the node applies to this side's heartbeat)
        self._state_timeout_s = consumer_timeout_s()
        self._cmd_counter, self._hb_counter = RollingCounter(), RollingCounter()
        self._step_counter, self._enable_counter = RollingCounter(), RollingCounter()
        self._hello_counter = RollingCounter()
        self._e2e: E2eSession | None = None
        self._recent_cmds: deque[int] = deque(maxlen=_RECENT)  # seqs modulo SEQ_MODULUS
        self._recent_steps: deque[int] = deque(maxlen=4)
        self._errors_checked = 0
        #: ERROR frames refusing frames this controller did not send (another node's)
        self.other_refusals = 0
        self._delivered: CanState | None = None
        self._steps = 0
        self._obs_seq = -1
        self._last_latency_s: float | None = None

    @classmethod
    def from_spec(cls, spec: DriverSpec, context: DriverContext) -> CanDriver:
        """``can://virtual/NAME``, ``can://remote/ws://127.0.0.1:PORT``, ``can://socketcan/can0``.

        Options: ``bitrate``, ``client_id``, ``timeout_s``, ``time_mode``, ``period_s``,
        ``log`` (a .blf/.asc path), ``fresh_wait_s``. Without them the time mode and
        the lockstep period come from ``context``.
        """
        if spec.host is None or not spec.path:
            raise ConfigError(f"driver URI {spec.uri!r}: expected can://interface/channel")
        if context.options.get("gui"):
            raise ConfigError("--gui is not available over CAN: the plant is a separate node")
        context.refuse_unknown_options("can", ("gui",))
        kwargs: dict[str, Any] = {
            "time_mode": context.time_mode,
            "period_s": context.period_s,
            "base_dir": context.base_dir,
        }
        return cls(spec.host, spec.path, **{**kwargs, **_options(spec)})

    @property
    def lockstep(self) -> bool:
        """True in lockstep mode."""
        return self.time_mode == "lockstep"

    @property
    def last_latency_s(self) -> float | None:
        """Command-to-application latency of the newest command resolved before the last
        read, s (None if none was)."""
        return self._last_latency_s

    @property
    def node_status(self) -> NodeStatus | None:
        """The last NODE_STATUS frame received."""
        return self._inbox.node

    @property
    def latencies_s(self) -> list[float]:
        """Every latency measured, s, in order."""
        return self._inbox.latency.samples_s

    @property
    def node_errors(self) -> list[ErrorFrame]:
        """The ERROR frames the node sent to this client (the newest 256)."""
        return self._inbox.node_errors

    @property
    def counter_errors(self) -> CounterCheck:
        """The rolling-counter errors of the STATE frames received."""
        return self._inbox.counter_errors

    @property
    def bad_frames(self) -> int:
        """Frames from the bus that did not decode."""
        return self._inbox.bad_frames

    # -- hooks -----------------------------------------------------------------------------
    def _configure(self) -> None:
        bus = open_bus(self.interface, self.channel, self.bitrate)
        self._link = link = CanLink(bus, self.log_path, name=f"{self.interface}/{self.channel}")
        try:
            link.start_receiver()
            period_us = round(self.period_s * 1e6) if self.lockstep else 0
            mode = HelloMode.LOCKSTEP if self.lockstep else HelloMode.REALTIME
            version = protocol_version()
            self._e2e = E2eSession(self.client_id, 0)  # before a session: key 0
            hello = Hello(
                client_id=self.client_id,
                version=version,
                mode=mode,
                period_us=period_us,
                counter=self._hello_counter.next(),
            )
            self._send(hello)
            inbox = self._inbox
            inbox.pump_until(
                link, lambda: inbox.ack is not None, "HELLO_ACK", refuse=frame_id(Hello)
            )
            ack = inbox.ack
            if ack is None:  # pump_until returned, so it came; for the type checker
                raise ProtocolError(f"{self.name}: no HELLO_ACK")
            if ack.version != version:
                raise ProtocolError(
                    f"{self.name}: the plant node speaks hilbench.dbc v{ack.version}, "
                    f"this controller v{version}"
                )
            self._e2e = E2eSession(self.client_id, ack.session_key)
            inbox.pump_until(link, lambda: inbox.latest is not None, "the first state")
            self._errors_checked = inbox.errors_total
        except BaseException:  # a failed configure releases what it opened (no _close follows)
            self._link = None
            link.close()
            raise

    def _activate(self) -> None:
        self._switch(True)
        self._heartbeat()

    def _deactivate(self) -> None:
        self._switch(False)

    def _close(self) -> None:
        link, self._link = self._link, None
        if link is None:
            return
        bye = Hello(
            client_id=self.client_id,
            version=protocol_version(),
            mode=HelloMode.BYE,
            counter=self._hello_counter.next(),
        )
        try:
            link.send(encode(bye, e2e=self._e2e))
        finally:
            link.close()

    def _write(self, cmd: Command) -> None:
        v = cmd.velocity_mm_s
        peak = max(abs(c) for c in v)
        scale = _V_MAX_MM_S / peak if peak > _V_MAX_MM_S else 1.0  # keep the direction
        seq = cmd.seq % SEQ_MODULUS
        if self._inbox.last_sent_seq < 0 and cmd.seq >= SEQ_MODULUS:
            raise ConfigError(
                f"{self.name}: a CAN session's first command number must be below "
                f"{SEQ_MODULUS} (got {cmd.seq}): the node counts the seq's wraps from there"
            )
        self._send(
            VelocityCommand(
                vx_mm_s=v[0] * scale,
                vy_mm_s=v[1] * scale,
                vz_mm_s=v[2] * scale,
                counter=self._cmd_counter.next(),
                seq=seq,
            ),
            epoch=cmd.seq // SEQ_MODULUS,
        )
        self._recent_cmds.append(seq)
        self._inbox.sent(cmd.seq, time.perf_counter())

    def _advance(self, period_s: float) -> None:
        self._heartbeat()
        if not self.lockstep:
            return
        if abs(period_s - self.period_s) > 1e-9:
            raise ConfigError(
                f"advance({period_s}) but the session's lockstep period is {self.period_s} s"
            )
        self._steps += 1
        step = self._steps % 256
        self._send(
            Step(client_id=self.client_id, seq=step, counter=self._step_counter.next()),
            epoch=self._steps // 256,
        )
        self._recent_steps.append(step)
        inbox = self._inbox

        def stepped() -> bool:
            self._check_refusals()  # raises if the node refused this STEP
            return inbox.latest is not None and inbox.latest.step == step

        inbox.pump_until(self._link, stepped, f"the state of STEP {step}")

    def _read(self) -> Observation:
        inbox, link = self._inbox, self._link
        inbox.pump(link, 0.0)
        if inbox.errors_total != self._errors_checked:
            self._check_refusals()
        if not self.lockstep and self.fresh_wait_s > 0 and inbox.latest is self._delivered:
            deadline = time.perf_counter() + self.fresh_wait_s

            def fresh() -> bool:
                return inbox.latest is not self._delivered

            while not fresh() and time.perf_counter() < deadline:
                inbox.pump(link, deadline - time.perf_counter(), stop=fresh)
        state = inbox.latest
        if state is None:
            raise LinkTimeoutError(f"{self.name}: no state from the plant node")
        if not self.lockstep:  # the DBC's consumer timeout, used on this side too
            silent_s = time.perf_counter() - inbox.latest_arrival_s
            if silent_s > self._state_timeout_s:
                raise LinkTimeoutError(
                    f"{self.name}: no STATE from the plant node for {silent_s * 1e3:.0f} ms "
                    f"(limit: the DBC's ConsumerTimeoutMs, {self._state_timeout_s * 1e3:.0f} ms)"
                )
        self._delivered = state
        self._last_latency_s = inbox.latency.take()
        self._obs_seq += 1
        return inbox.observation(self._obs_seq, state)

    # -- refusals --------------------------------------------------------------------------
    def _check_refusals(self) -> None:
        """Look at the ERROR frames received since the last look: raise ProtocolError for
        one refusing this controller's own COMMAND or STEP, count the others."""
        inbox = self._inbox
        new = inbox.errors_total - self._errors_checked
        if new <= 0:
            return
        self._errors_checked = inbox.errors_total
        for error in inbox.node_errors[-new:]:
            if error.code in _OWN_REFUSALS and self._is_own(error):
                what = "COMMAND" if error.ref_id == frame_id(VelocityCommand) else "STEP"
                raise ProtocolError(
                    f"{self.name}: the plant node on {self.interface}/{self.channel} refused "
                    f"this controller's {what} seq {error.ref_seq}: {error.code.name} "
                    f"(ERROR code {int(error.code)}; docs/can.md)"
                )
            self.other_refusals += 1

    def _is_own(self, error: ErrorFrame) -> bool:
        if error.ref_id == frame_id(VelocityCommand):
            return error.ref_seq in self._recent_cmds
        if error.ref_id == frame_id(Step):
            return error.ref_seq in self._recent_steps
        return False

    # -- bus -------------------------------------------------------------------------------
    def _send(self, msg: Any, epoch: int = 0) -> None:
        if self._link is None:
            raise ConfigError(f"{self.name}: not configured")
        self._link.send(encode(msg, e2e=self._e2e, epoch=epoch))

    def _heartbeat(self) -> None:
        self._send(Heartbeat(client_id=self.client_id, counter=self._hb_counter.next()))

    def _switch(self, on: bool) -> None:
        inbox = self._inbox
        inbox.node = None
        self._send(Enable(client_id=self.client_id, on=on, counter=self._enable_counter.next()))
        word = "ENABLE" if on else "DISABLE"
        inbox.pump_until(
            self._link,
            lambda: (
                inbox.node is not None
                and inbox.node.holder == self.client_id
                and inbox.node.enabled == on
            ),
            f"NODE_STATUS after {word}",
            refuse=frame_id(Enable),
        )
        self._errors_checked = inbox.errors_total  # any refusal meanwhile was answered above


def _options(spec: DriverSpec) -> dict[str, Any]:
    """The constructor's keyword arguments for a URI's ``?key=value`` options."""
    options = dict(spec.options)
    unknown = sorted(set(options) - set(_OPTIONS))
    if unknown:
        raise ConfigError(f"driver URI {spec.uri!r}: unknown option(s) {unknown}")
    kwargs: dict[str, Any] = {}
    try:
        for key in ("bitrate", "client_id"):
            if key in options:
                kwargs[key] = int(options[key])
        for key in ("timeout_s", "fresh_wait_s", "period_s"):
            if key in options:
                kwargs[key] = float(options[key])
    except ValueError as exc:
        raise ConfigError(f"driver URI {spec.uri!r}: {exc}") from None
    if "time_mode" in options:
        kwargs["time_mode"] = options["time_mode"]
    if "log" in options:
        kwargs["log_path"] = options["log"]
    return kwargs
