"""Two laws for test_kernel: one calls the other, as the engine's laws do."""

import math

from bam_control.kernel import law


@law
def damped(x: float, c: float) -> float:
    """A law with libm math in it (its compiled result must equal CPython's)."""
    return c * x * x + math.sin(x) - math.tanh(0.5 * x)


@law
def pair(x: float, y: float) -> tuple[float, float]:
    """A law returning a tuple, calling another law."""
    a = damped(x, 0.25)
    return a + y, a - y


def loop(n: int, x: float) -> tuple[float, int]:
    """A kernel: n steps over the laws, a sum and a branch count."""
    s = 0.0
    hits = 0
    for i in range(n):
        a, b = pair(x + 0.001 * i, 1.0)
        s += a * b
        if a > b + 2.0:
            hits += 1
    return s, hits
