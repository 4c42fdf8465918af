"""The controller half of a run: the two-axis ADRC behind the loop's ``control`` stage.

Per tick it takes the observation's hand and target image positions (px), steps
the :class:`~hil_bench.adrc.ImageSpaceADRC`, and maps its two axis controls to a
Cartesian hand velocity (mm/s) through the scenario's :class:`AxisPairing`.

A command is never computed from bad or stale data: when the hand or the target
is missing (not detected) or the observation repeats the previous sequence
number, the ADRC is not stepped and the *stale policy* decides what is sent:

* ``"zero"`` (default) -- zero velocity; the ESO is told the applied control
  was zero, so it does not integrate a control that never happened;
* ``"hold"`` -- the last velocity again.

The controller never reads ``Observation.truth``; only the log does.
"""

from __future__ import annotations

from typing import Literal

from drivers.types import Observation
from hil_bench.adrc import ControllerParams, ImageSpaceADRC
from hil_bench.controllers.pairing import AxisPairing
from hil_bench.errors import ConfigError
from hil_bench.runtime.loop import Tick
from hil_bench.types import Vector3

StalePolicy = Literal["zero", "hold"]
_ZERO: Vector3 = (0.0, 0.0, 0.0)


class EyeHandController:
    """Two-axis ADRC + pairing + stale policy, as the loop's ``control(obs, tick)``.

    Args:
        params: the two axes' ADRC parameters.
        period_s: sampling period ``h``, s.
        pairing: which signed robot axis each image axis's control drives.
        stale_policy: ``"zero"`` or ``"hold"`` (see the module docstring).
    """

    def __init__(
        self,
        params: ControllerParams,
        period_s: float,
        pairing: AxisPairing,
        stale_policy: StalePolicy = "zero",
    ) -> None:
        if stale_policy not in ("zero", "hold"):
            raise ConfigError(f"stale_policy = {stale_policy!r}: must be 'zero' or 'hold'")
        self.adrc = ImageSpaceADRC(params, period_s)
        self.pairing = pairing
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

    def control(self, obs: Observation, tick: Tick) -> Vector3:
        """The loop's control stage: observation -> hand velocity (mm/s, base frame)."""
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
