"""Suite-wide test settings.

Hypothesis runs derandomised (the same examples every run: the suite is
deterministic, as a test suite here must be) and without per-example deadlines
(a loaded CI machine must not turn a slow example into a failure; pytest-timeout
bounds every test instead).
"""

from hypothesis import settings

settings.register_profile("hil-bench", deadline=None, derandomize=True)
settings.load_profile("hil-bench")
