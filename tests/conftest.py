"""Test configuration: float64 everywhere (jaxflick also switches it on at import)."""

import os

# Single-threaded OpenBLAS (the LAPACK behind every ROS2 LU): on 2 shared cores its thread
# synchronization made a 147 x 147 LU 400x slower (benchmarks/results_rod.md). Must precede
# the first numpy import; an explicit setting from outside wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
