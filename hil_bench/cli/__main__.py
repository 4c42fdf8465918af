"""``python -m hil_bench.cli``: the ``hil-bench`` console script."""

from hil_bench.cli import main

raise SystemExit(main())
