"""Probe: would compiled root finding (numba) make the LSCF chart fast enough, and at what cost?

The roots of the denominator polynomials are most of the time of an LSCF stabilization chart
at short order ranges (orders 2..80 of the six-mode benchmark system: about 11 of 23 ms).
This probe takes the LSCF denominators of that system for orders 2..2P and, on the same
coefficients, times

- modalid's roots (``_lscf._roots``: companion eigenvalues below 56 roots, Aberth-Ehrlich
  sweeps in numpy above, each order warm-started from the previous one), and
- the same Aberth-Ehrlich chain compiled by numba, for every order;

checks that both give the same roots, and measures in fresh processes what numba would add
to every command-line run: ``import numba`` and the first call, with an empty and with a
filled on-disk cache. numba is not a dependency of modalid: ``pip install numba`` to run
this; without it the probe says so and exits 2.

Run ``python3 bench/probe_compiled_roots.py [--orders P] [--repeat N]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from six_modes import BAND, noisy_frf, system

from modalid.identify import _lscf

try:
    import numba
except ImportError:  # the probe is about numba: nothing to compare without it
    numba = None

_TOL, _MAX_ITERATIONS = 1e-6, 60  # as modalid's _roots


def _aberth(c, z, tol, max_iterations):
    """Aberth-Ehrlich on the real monic polynomial ``sum c[r] z^r`` from the roots z."""
    n = c.size - 1
    active = np.ones(n, dtype=np.bool_)
    for _ in range(max_iterations):
        moving = False
        for i in range(n):
            if not active[i]:
                continue
            zi = z[i]
            if abs(zi) <= 1.0:  # Horner on D, else on the reversed polynomial in 1/z
                p, dp = c[n] + 0j, 0j
                for r in range(n - 1, -1, -1):
                    dp = dp * zi + p
                    p = p * zi + c[r]
                ratio = dp / p
            else:
                u = 1.0 / zi
                q, dq = c[0] + 0j, 0j
                for r in range(1, n + 1):
                    dq = dq * u + q
                    q = q * u + c[r]
                ratio = n * u - u * u * dq / q
            pull = 0j
            for j in range(n):
                if j != i:
                    pull += 1.0 / (zi - z[j])
            newton = 1.0 / ratio
            step = newton / (1.0 - newton * pull)
            if not (np.isfinite(step.real) and np.isfinite(step.imag)):
                return z, False
            z[i] = zi - step
            if abs(step) <= tol * max(abs(zi), 1e-3):
                active[i] = False
            else:
                moving = True
        if not moving:
            return z, True
    return z, False


# compiled once per process, or loaded from numba's on-disk cache
_aberth_compiled = None if numba is None else numba.njit(cache=True, nogil=True)(_aberth)


def _starts(fresh: int):
    """Starting points of the roots an order adds (as modalid's _roots)."""
    k = np.arange(fresh)
    return (0.9 + 0.05 * k / max(fresh, 1)) * np.exp(
        1j * (2 * np.pi * (k + 0.5) / max(fresh, 1) + 0.1234)
    )


def chain_modalid(coefficients):
    roots, previous = [], None
    for c in coefficients:
        previous = _lscf._roots(c, previous)
        roots.append(previous)
    return roots


def chain_numba(kernel, coefficients):
    roots, previous = [], None
    for c in coefficients:
        scalar = np.ascontiguousarray(c[:, 0, 0])
        fresh = scalar.size - 1 - (0 if previous is None else previous.size)
        z = _starts(fresh) if previous is None else np.concatenate([previous, _starts(fresh)])
        z, converged = kernel(scalar, z, _TOL, _MAX_ITERATIONS)
        previous = z if converged else _lscf._companion_roots(c)
        roots.append(previous)
    return roots


def best(function, repeat: int) -> float:
    function()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return float(np.min(times))


def coefficients_of(p: int):
    frf = noisy_frf(system(), 0).band(*BAND)
    orders = tuple(range(2, 2 * p + 1, 2))
    return list(_lscf.denominators(frf.freq, frf.values.reshape(-1, 1, frf.freq.size), orders))


_CHILD = """
import json, sys, time
sys.path.insert(0, {bench!r})
import numpy as np
start = time.perf_counter()
import numba
imported = time.perf_counter()
import probe_compiled_roots as probe
loaded = time.perf_counter()
probe._aberth_compiled(np.array([0.5, 0.0, 1.0]), probe._starts(2), 1e-6, 60)
print(json.dumps({{"import": imported - start, "first_call": time.perf_counter() - loaded}}))
"""


def in_fresh_process(cache: str) -> dict:
    """``import numba`` (after numpy) and the kernel's first call, in a new interpreter."""
    code = _CHILD.format(bench=os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, NUMBA_CACHE_DIR=cache),
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def cli_import_time() -> float:
    code = ("import time; t = time.perf_counter(); import modalid.cli; "
            "print(time.perf_counter() - t)")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True).stdout
    return float(out.strip())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--orders", type=int, default=40, help="P: orders 2..2P (default 40)")
    parser.add_argument("--repeat", type=int, default=20, help="timing repeats (best of)")
    args = parser.parse_args()
    if numba is None:
        print("numba is not installed: pip install numba to run this probe", file=sys.stderr)
        sys.exit(2)
    coefficients = coefficients_of(args.orders)
    with tempfile.TemporaryDirectory() as cache:
        cold = in_fresh_process(cache)
        warm = in_fresh_process(cache)
    kernel = _aberth_compiled
    ours, theirs = chain_modalid(coefficients), chain_numba(kernel, coefficients)
    mismatch = max(float(np.max(np.min(np.abs(a[:, None] - b[None, :]), axis=1)))
                   for a, b in zip(ours, theirs, strict=True))
    t_ours = best(lambda: chain_modalid(coefficients), args.repeat)
    t_numba = best(lambda: chain_numba(kernel, coefficients), args.repeat)
    print(f"LSCF denominators of the six-mode system, orders 2..{2 * args.orders} "
          f"({len(coefficients)} polynomials); numba {numba.__version__}")
    print(f"  roots, modalid (companion below 56 roots, numpy Aberth above): "
          f"{t_ours * 1e3:7.2f} ms")
    print(f"  roots, numba-compiled Aberth chain (every order):               "
          f"{t_numba * 1e3:7.2f} ms  ({t_ours / t_numba:.1f}x less)")
    print(f"  largest distance between the two tools' roots: {mismatch:.1e}")
    print("  what numba adds to every fresh process (a command-line run):")
    print(f"    import numba {warm['import'] * 1e3:.0f} ms; first call "
          f"{cold['first_call'] * 1e3:.0f} ms (empty cache: compiles), "
          f"{warm['first_call'] * 1e3:.0f} ms (filled cache: loads)")
    print(f"    against: import modalid.cli {cli_import_time() * 1e3:.0f} ms, and "
          f"{(t_ours - t_numba) * 1e3:.1f} ms saved per chart")


if __name__ == "__main__":
    main()
