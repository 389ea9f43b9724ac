"""aliasing: render texture-mapped scenes with an own rasterizer and measure how texture filters
alias or blur, what they store and what they cost."""

import os

# numba runs its parallel kernels on OpenMP when a runtime is installed. OpenMP's worker threads
# spin after each parallel region by default, stealing a core from the single-threaded numpy
# steps between kernels: on 2 cores a 1024^2 bilinear frame took 52 ms spinning, 33 ms passive.
# Set before numba starts its thread pool; a user's own setting wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__version__ = "0.1.0"

import aliasing.jit  # noqa: E402,F401  (numba's cache keyed by content, before any kernel is defined)
