"""The compiled engine's common ground: the jit settings, its cache, the scalar functions it compiles.

Every kernel module (:mod:`.compiled`, :mod:`.kernel_nets`, :mod:`.kernel_learners`,
:mod:`.kernel_plant`) imports this one first. It drops the kernels' numba cache when a compiled
source changed (numba keys a cache on the defining file only), sets the one ``_jit`` every kernel
uses (``cache=True``, ``nogil=True``, ``error_model="numpy"``), compiles the readable code's scalar
functions (*the same functions*, not copies: :func:`~adpilot.control.pid.pid_step`,
:func:`~adpilot.plant.actuator.actuator_step`, :func:`~adpilot.control.base.wrap_angle`, ...), and
holds the layout of the packed controller arrays that the kernels and :mod:`.kernel_pack` share.
"""

from __future__ import annotations

import numba

from ..control.adhdp_config import schedule_at
from ..control.base import utility_eq28, wrap_angle
from ..control.heading_filter import (
    biquad_step,
    notch_coefficients,
    notch_frequency,
    observer_step,
    schedule_index,
)
from ..control.parallel import select_rudder_code
from ..control.pid import pid_step
from ..control.pid_nomoto import scheduled_pd_gains
from ..control.wave_estimator import estimator_step
from ..plant.actuator import actuator_step
from ..plant.sea import sea_rates, wave_yaw_step
from ..plant.sensors import measured
from ..plant.ship.abkowitz import abkowitz_rates
from ..plant.ship.mmg import mmg_rates
from ..plant.ship.nonlinear import kinematics
from .plant import leg_target, range_code


def _drop_stale_cache() -> None:
    """Delete the kernels' numba cache when a module whose functions they compile has changed.

    numba keys the cache of a kernel on the file that defines it alone: an edit to, say,
    :func:`~adpilot.plant.ship.mmg.mmg_rates`, or to a network pass in :mod:`.kernel_nets` that
    :func:`~adpilot.sim.compiled.run_kernel` inlines, would otherwise leave the old compiled code in
    use (and the engines apart). The sources of the compiled functions and of every kernel module
    are hashed into one stamp next to the cache; a different hash removes every kernel module's
    cache files, which numba then rebuilds.
    """
    import hashlib
    import importlib
    from pathlib import Path

    here = Path(__file__).resolve()
    kernels = ("compiled", "kernel_base", "kernel_learners", "kernel_nets", "kernel_plant")
    deps = (
        "adpilot.control.adhdp_config",
        "adpilot.control.base",
        "adpilot.control.heading_filter",
        "adpilot.control.parallel",
        "adpilot.control.pid",
        "adpilot.control.pid_nomoto",
        "adpilot.control.wave_estimator",
        "adpilot.plant.actuator",
        "adpilot.plant.sea",
        "adpilot.plant.sensors",
        "adpilot.plant.ship.abkowitz",
        "adpilot.plant.ship.mmg",
        "adpilot.plant.ship.nonlinear",
        "adpilot.sim.plant",
    )
    h = hashlib.sha256()
    try:
        for name in deps:
            h.update(Path(importlib.import_module(name).__file__).read_bytes())
        for k in kernels:  # read, not imported: they import this module
            h.update((here.parent / f"{k}.py").read_bytes())
        cache = here.parent / "__pycache__"
        stamp = cache / "kernels.deps"
        if stamp.is_file() and stamp.read_text() == h.hexdigest():
            return
        for k in kernels:
            for f in cache.glob(f"{k}.*.nb[ic]"):
                f.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        stamp.write_text(h.hexdigest())
    except OSError:  # a read-only install: numba then falls back to compiling in memory
        pass


_drop_stale_cache()

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")

_pid_step = _jit(pid_step)
_sched_gains = _jit(scheduled_pd_gains)
_actuator_step = _jit(actuator_step)
_wrap = _jit(wrap_angle)
_utility = _jit(utility_eq28)
_sched = _jit(schedule_at)
_select = _jit(select_rudder_code)
_leg_target = _jit(leg_target)
_range_code = _jit(range_code)
_mmg_rates = _jit(mmg_rates)
_abk_rates = _jit(abkowitz_rates)
_kinematics = _jit(kinematics)
_sea_rates = _jit(sea_rates)
_wave_step = _jit(wave_yaw_step)
_biquad = _jit(biquad_step)
_notch_coef = _jit(notch_coefficients)
_notch_freq = _jit(notch_frequency)
_obs_step = _jit(observer_step)
_est_step = _jit(estimator_step)
_measured = _jit(measured)
_sched_index = _jit(schedule_index)

#: controller family → kernel code
FAMILIES = {"pid": 0, "adhdp": 1, "rbf": 2, "parallel": 3}

# indices into the ADHDP float parameters (ap), integer parameters (ai) and state (ast)
_AP = (
    "alpha clr_i clr_f clr_tc alr_i alr_f alr_tc exp_i exp_f exp_tc c_thr a_thr clip max_norm "
    "q_limit w_limit period e_scale edot_scale rudder_scale"
).split()
_AI = "critic_td actor_q c_cycles a_cycles c_bias a_bias".split()
# ast: 0 time, 1 diverged, 2 q_prev, 3 q_prev valid, 4 reason code, 5 Q at divergence, 6 time at divergence
