"""The controller half of a run: the two-axis ADRC behind the loop's ``control`` stage.

Per tick it takes the observation's hand and target image positions (px), steps
the :class:`~hil_bench.adrc.ImageSpaceADRC`, and maps its two axis controls to a
Cartesian hand velocity (mm/s) through the scenario's :class:`AxisPairing`, or
through the pairing or :class:`~hil_bench.controllers.probe.Decoupling` that its
:class:`~hil_bench.controllers.probe.DirectionProbe` finds first: then the first
ticks are the probe's exploratory moves (``probing`` is True), and a probe that
cannot tell the directions stops the run (``probe_failed``, with its reason).

A command is never computed from bad or stale data: when the hand or the target
is missing (not detected) or the observation repeats the previous sequence
number, the ADRC is not stepped and the *stale policy* decides what is sent:

* ``"zero"`` (default) -- zero velocity; the ESO is told the applied control
  was zero, so it does not integrate a control that never happened;
* ``"hold"`` -- the last velocity again.

The controller never reads ``Observation.truth``; only the log does.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

from drivers.types import Observation
from hil_bench.adrc import ControllerParams, ImageSpaceADRC
from hil_bench.controllers.pairing import AxisPairing
from hil_bench.controllers.probe import Decoupling, DirectionProbe, ProbeError, ProbeResult
from hil_bench.errors import ConfigError
from hil_bench.runtime.loop import RunStopped, Tick
from hil_bench.types import Vector3

StalePolicy = Literal["zero", "hold"]
AxisMap = AxisPairing | Decoupling
_ZERO: Vector3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ProbeUse:
    """What to take from a probe: ``"pairing"`` or ``"decouple"``, and whether its
    measured gains replace the ADRC's J_hat (``j_hat``)."""

    probe: DirectionProbe
    mode: Literal["pairing", "decouple"] = "pairing"
    j_hat: bool = False


class EyeHandController:
    """Two-axis ADRC + pairing + stale policy, as the loop's ``control(obs, tick)``.

    Args:
        params: the two axes' ADRC parameters.
        period_s: sampling period ``h``, s.
        pairing: which signed robot axis each image axis's control drives; None when
            ``probe`` finds it.
        stale_policy: ``"zero"`` or ``"hold"`` (see the module docstring).
        probe: probe first, and use what it finds (:class:`ProbeUse`).
    """

    def __init__(
        self,
        params: ControllerParams,
        period_s: float,
        pairing: AxisMap | None,
        stale_policy: StalePolicy = "zero",
        probe: ProbeUse | None = None,
    ) -> None:
        if stale_policy not in ("zero", "hold"):
            raise ConfigError(f"stale_policy = {stale_policy!r}: must be 'zero' or 'hold'")
        if (pairing is None) == (probe is None):
            raise ConfigError("give the controller a pairing or a probe, one of them")
        self.params, self.period_s = params, period_s
        self.adrc = ImageSpaceADRC(params, period_s)
        #: the map from the two controls to robot axes (placeholder until the probe ends)
        self.pairing: AxisMap = pairing if pairing is not None else AxisPairing()
        self._probe = probe
        #: what the probe measured, once it has
        self.probe_result: ProbeResult | None = None
        self.stale_policy: StalePolicy = stale_policy
        self.last_velocity_mm_s: Vector3 = _ZERO
        #: the two axis controls (mm/s) of the last tick, after the stale policy
        self.u_mm_s: tuple[float, float] = (0.0, 0.0)
        #: ticks on which the ADRC was not stepped (missing or stale observation)
        self.held_ticks = 0
        #: ticks whose observation was stale (seq not above the newest seen)
        self.stale_ticks = 0
        #: whether the last tick held (True) or stepped the ADRC (False)
        self.held = False
        #: whether the last tick's observation was stale
        self.stale = False
        self._newest_seq = -1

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
        if use.j_hat:
            gains = (
                (pairing.gain, pairing.gain)
                if isinstance(pairing, Decoupling)
                else pairing.effective_gains_px_per_mm(result.jacobian_px_per_mm())
            )
            params = self.params
            self.params = dataclasses.replace(
                params,
                x=params.x.replace(j_hat_px_per_mm=gains[0]),
                y=params.y.replace(j_hat_px_per_mm=gains[1]),
            )
            self.adrc = ImageSpaceADRC(self.params, self.period_s)
        self.adrc.reset()  # the ADRC starts from the hand as it is after the probe
        self._probe = None
        return None

    def control(self, obs: Observation, tick: Tick) -> Vector3:
        """The loop's control stage: observation -> hand velocity (mm/s, base frame)."""
        if self._probe is not None:
            velocity = self._probe_tick(obs)
            if velocity is not None:
                self.held, self.stale = False, False
                self.u_mm_s = (0.0, 0.0)
                self.last_velocity_mm_s = velocity
                return velocity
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
                self.u_mm_s = (0.0, 0.0)
                self.adrc.set_applied(self.u_mm_s)
                self.last_velocity_mm_s = _ZERO
            return self.last_velocity_mm_s
        self.held = False
        u_x, u_y = self.adrc.step(target, hand)
        self.u_mm_s = (u_x, u_y)
        self.last_velocity_mm_s = self.pairing.to_robot_velocity_mm_s(u_x, u_y)
        return self.last_velocity_mm_s
