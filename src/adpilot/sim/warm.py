"""Compile the compiled engine's kernels into numba's cache before they are needed.

A fresh install compiles its kernels on first use (≈ 50 s of CPU for all of them on a 2-core
machine, most of it :func:`~adpilot.sim.compiled.run_kernel`), and so does every process that
starts before the cache holds them: each worker of a process pool, each test worker, each
``adpilot sil`` a test launches. :func:`warm_up` runs one two-second episode of each kind of run
(a kernel per argument signature: the linear plant, a nonlinear hull, a sea state with the wave
observer, and the plant stepper that controllers without a kernel use) so that the cache holds
them all; later processes load them in a fraction of a second. The test suite calls it once
before its workers start (``tests/conftest.py``).
"""

from __future__ import annotations

import time

__all__ = ["KINDS", "warm_up"]

#: The kinds of runs :func:`warm_up` compiles (each a signature of the kernels).
KINDS = ("linear", "nonlinear", "sea")

_SCENARIO = {"name": "warm-up", "duration_s": 2.0,
             "setpoint": [{"t_s": 0.0, "heading_deg": 5.0}, {"t_s": 1.0, "heading_deg": 0.0}]}  # fmt: skip


def _specs(kind: str):
    from .spec import RunSpec

    if kind == "linear":
        return [RunSpec.create(c, scenario=_SCENARIO, rudder="fast") for c in ("pid-tuned", "adhdp", "learned", "mpc")]
    if kind == "nonlinear":
        return [RunSpec.create(c, scenario=_SCENARIO, ship="kvlcc2-mmg", rudder="solas", dt_s=0.05) for c in
                ("pid-tuned", "mpc")]  # fmt: skip
    sea = {"disturbance": "ss5", "heading_filter": "observer", "sensors": "marine", "rudder": "fast", "dt_s": 0.05}
    return [RunSpec.create(c, scenario=_SCENARIO, **sea) for c in ("pid-tuned", "mpc")]


def warm_up(kinds: tuple[str, ...] = KINDS) -> float:
    """Run one short episode of each of ``kinds`` on the compiled engine; return the seconds it took.

    Nothing is returned of the runs themselves. Without numba it does nothing (and returns 0).

    Raises
    ------
    ConfigError
        An unknown kind.
    """
    from ..errors import ConfigError
    from .engine import compiled_available, run

    for k in kinds:
        if k not in KINDS:
            raise ConfigError("kinds", k, f"must be among {list(KINDS)}")
    if not compiled_available():
        return 0.0
    t0 = time.monotonic()
    for k in kinds:
        for spec in _specs(k):
            run(spec, "compiled")
    return time.monotonic() - t0
