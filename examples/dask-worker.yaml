# Dask settings for the workers of a hil-bench sweep on a cluster you start yourself
# (docs/scaling.md). `--executor dask-local:N` applies the same ones itself
# (hil_bench.executors.DASK_WORKER_CONFIG; a test keeps the two equal).
#
# Put this file in ~/.config/dask/ on each worker machine, or point DASK_CONFIG at the
# folder that holds it, before `dask worker` starts.
distributed:
  worker:
    profile:
      enabled: false            # its stack sampling cost 13-17 % of a point's time
    memory:
      monitor-interval: 1s      # not 100 ms
  admin:
    tick:
      interval: 1s              # not 20 ms
    system-monitor:
      interval: 5s              # not 0.5 s
  nanny:
    pre-spawn-environ:
      MALLOC_TRIM_THRESHOLD_: null  # not 65536: keeps glibc's adaptive mmap threshold
