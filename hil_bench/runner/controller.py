"""The controller half of a run: a control law behind the loop's ``control`` stage.

Per tick it takes the observation's hand and target image positions (px) and steps
the scenario's :class:`~hil_bench.controllers.law.ControlLaw` (the paper's ADRC, or a
baseline), which returns a Cartesian hand velocity (mm/s). The law is started with
the scenario's :class:`AxisPairing`, or with the pairing or
:class:`~hil_bench.controllers.probe.Decoupling` that the
:class:`~hil_bench.controllers.probe.DirectionProbe` finds first: then the first
ticks are the probe's exploratory moves (``probing`` is True), and a probe that
cannot tell the directions stops the run (``probe_failed``, with its reason).

A command is never computed from bad or stale data: when the hand or the target
is missing (not detected) or the observation repeats the previous sequence
number, the law is not stepped and the *stale policy* decides what is sent:

* ``"zero"`` (default) -- zero velocity; the law is told the applied command was
  zero, so an ESO does not integrate a control that never happened;
* ``"hold"`` -- the last velocity again.

The controller never reads ``Observation.truth``; only the log does, and the
calibrated reference law (``true_jacobian``), which exists to show what a full
calibration buys.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from drivers.types import Observation
from hil_bench.controllers.law import AxisMap, ControlLaw, LawStart
from hil_bench.controllers.pairing import AxisPairing
from hil_bench.controllers.probe import Decoupling, DirectionProbe, ProbeError, ProbeResult
from hil_bench.errors import ConfigError
from hil_bench.runtime.loop import RunStopped, Tick
from hil_bench.types import Vector3

StalePolicy = Literal["zero", "hold"]
_ZERO: Vector3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ProbeUse:
    """What to take from a probe: ``"pairing"`` or ``"decouple"``."""

    probe: DirectionProbe
    mode: Literal["pairing", "decouple"] = "pairing"


class EyeHandController:
    """A control law + the probe + the stale policy, as the loop's ``control(obs, tick)``.

    Args:
        law: the control law (ADRC or a baseline).
        period_s: sampling period ``h``, s.
        pairing: which signed robot axis each image axis's control drives; None when
            ``probe`` finds it.
        stale_policy: ``"zero"`` or ``"hold"`` (see the module docstring).
        probe: probe first, and use what it finds (:class:`ProbeUse`).
    """

    def __init__(
        self,
        law: ControlLaw,
        period_s: float,
        pairing: AxisMap | None,
        stale_policy: StalePolicy = "zero",
        probe: ProbeUse | None = None,
    ) -> None:
        if stale_policy not in ("zero", "hold"):
            raise ConfigError(f"stale_policy = {stale_policy!r}: must be 'zero' or 'hold'")
        if (pairing is None) == (probe is None):
            raise ConfigError("give the controller a pairing or a probe, one of them")
        self.law = law
        self.period_s = period_s
        #: the map from the two controls to robot axes (placeholder until the probe ends)
        self.pairing: AxisMap = pairing if pairing is not None else AxisPairing()
        self._probe = probe
        #: what the probe measured, once it has
        self.probe_result: ProbeResult | None = None
        self.stale_policy: StalePolicy = stale_policy
        self.last_velocity_mm_s: Vector3 = _ZERO
        #: ticks on which the law was not stepped (missing or stale observation)
        self.held_ticks = 0
        #: ticks whose observation was stale (seq not above the newest seen)
        self.stale_ticks = 0
        #: whether the last tick held (True) or stepped the law (False)
        self.held = False
        #: whether the last tick's velocity was one of the probe's moves
        self.probe_move = False
        #: whether the last tick's observation was stale
        self.stale = False
        self._newest_seq = -1
        if pairing is not None:
            law.start(LawStart(period_s, pairing, _axes_of(pairing)))

    @property
    def u_mm_s(self) -> tuple[float, float] | None:
        """The two image-axis controls (mm/s) of the last tick, for a law that has them
        (zero during the probe); None for a law that commands the hand directly."""
        controls = self.law.controls_mm_s
        if self._probe is not None or self.probe_move:
            return None if controls is None else (0.0, 0.0)
        return controls

    @property
    def probing(self) -> bool:
        """Whether the probe's exploratory moves are still going on."""
        return self._probe is not None

    @property
    def moving_to_probe(self) -> bool:
        """Whether this tick is one of the probe's moves (the approach's first tick, which
        takes the probe's result, is not)."""
        return self._probe is not None and not self._probe.probe.done

    def _probe_tick(self, obs: Observation) -> Vector3 | None:
        """The probe's velocity this tick, or None once it is done (its result applied)."""
        use = self._probe
        assert use is not None
        try:
            fresh = obs.seq > self._newest_seq
            velocity = use.probe.command(obs.hand_px, fresh)
            if velocity is not None:
                if fresh:
                    self._newest_seq = obs.seq
                return velocity
            result = use.probe.result()
            pairing: AxisMap = result.decoupling() if use.mode == "decouple" else result.pairing()
        except ProbeError as exc:
            raise RunStopped("probe_failed", str(exc)) from None
        self.pairing = pairing
        self.probe_result = result
        gains = (
            (pairing.gain, pairing.gain)
            if isinstance(pairing, Decoupling)
            else pairing.effective_gains_px_per_mm(result.jacobian_px_per_mm())
        )
        self.law.start(
            LawStart(
                self.period_s,
                pairing,
                result.axes,
                response_px_per_mm=result.jacobian_px_per_mm(),
                gains_px_per_mm=gains,
            )
        )
        self._probe = None
        return None

    def control(self, obs: Observation, tick: Tick) -> Vector3:
        """The loop's control stage: observation -> hand velocity (mm/s, base frame)."""
        if self._probe is not None:
            velocity = self._probe_tick(obs)
            if velocity is not None:
                self.held, self.stale, self.probe_move = False, False, True
                self.last_velocity_mm_s = velocity
                return velocity
        self.probe_move = False
        hand, target = obs.hand_px, obs.target_px
        self.stale = stale = obs.seq <= self._newest_seq
        if stale:
            self.stale_ticks += 1
        else:
            self._newest_seq = obs.seq
        if hand is None or target is None or stale:
            self.held = True
            self.held_ticks += 1
            if self.stale_policy == "zero":
                self.last_velocity_mm_s = _ZERO
            self.law.hold(self.last_velocity_mm_s)
            return self.last_velocity_mm_s
        self.held = False
        law = self.law
        state, truth = obs.robot_state, obs.truth
        self.last_velocity_mm_s = law.step(
            target,
            hand,
            None if state is None else state.hand_mm,
            truth.jacobian_px_per_mm if law.needs_truth and truth is not None else None,
        )
        return self.last_velocity_mm_s


def _axes_of(axis_map: AxisMap) -> tuple[int, ...]:
    """The robot axes an axis map drives."""
    if isinstance(axis_map, Decoupling):
        return axis_map.axes
    return (axis_map.x_axis, axis_map.y_axis)
