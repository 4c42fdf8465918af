"""hil-bench: a PyBullet hardware-in-the-loop testbench for calibration-free
robotic eye-hand coordination with an auto disturbance-rejection controller
(ADRC), after Su, Qiu, Ma and Woo.

Sub-packages: :mod:`hil_bench.adrc` (the controller), :mod:`hil_bench.plant`
(the PyBullet robot), :mod:`hil_bench.vision` (camera model, rendering,
detection). Drivers live in the top-level :mod:`drivers` package and robot
models in :mod:`robots`.
"""

__version__ = "0.1.0"
