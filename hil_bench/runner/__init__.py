"""The controller process: the eye-hand controller, the detect stage, and a whole run.

* :mod:`.controller` -- :class:`EyeHandController`: the two-axis ADRC, the pairing of
  image axes to robot axes, and the policy for missing or stale observations.
* :mod:`.detection` -- the detect stage (frame -> image positions).
* :mod:`.faults` -- :func:`~.faults.wrap_faults`: the scenario's ``[faults]`` as driver wrappers.
* :mod:`.rows` -- one run-log row per tick.
* :mod:`.run` -- :func:`run_scenario`: driver, loop, log, summary and figures.
"""

from hil_bench.runner.controller import EyeHandController
from hil_bench.runner.run import RunResult, run_scenario

__all__ = ["EyeHandController", "RunResult", "run_scenario"]
