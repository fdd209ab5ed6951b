"""The instruments: a compass and a rate gyro with stated noise and the compass's resolution.

``simulation.sensors`` names one of :data:`SENSORS`. At every control instant the controller's
compass reads ψ + ψ_w + n_c, rounded to the resolution q, and its rate gyro r + ψ̇_w + n_g, with
n_c, n_g white and Gaussian per control sample (drawn once per run from the run's sensor
generator, the third of the seed's split, so the noise and controller streams of a run are those
of the ideal instruments). The convention is per control sample: the same standard deviation
whatever the control period (an instrument read at the autopilot's rate).

``"ideal"`` (the default) has no noise and no resolution, as every result before the sensors
existed. ``"marine"`` is a modelling choice of the order of a ship's gyrocompass read over NMEA 0183
(0.1° RMS, the HDT sentence's 0.1° resolution) and a MEMS rate gyro (0.05 °/s RMS); the
course-keeping limit (:mod:`adpilot.control.lqg`) is computed for it.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError

__all__ = ["SENSORS", "check_sensors", "measured", "sensor_noise"]

#: (compass noise [deg RMS], compass resolution [deg], rate gyro noise [deg/s RMS]) per control sample.
SENSORS: dict[str, tuple[float, float, float]] = {
    "ideal": (0.0, 0.0, 0.0),
    "marine": (0.1, 0.1, 0.05),
}


def check_sensors(name: object) -> tuple[float, float, float]:
    """The instruments ``name`` stands for, or a one-line error naming the allowed ones."""
    if not isinstance(name, str) or name not in SENSORS:
        raise ConfigError("simulation.sensors", name, f"must be one of {list(SENSORS)}")
    return SENSORS[name]


def sensor_noise(name: str, n_instants: int, rng: np.random.Generator | None) -> tuple[np.ndarray, float]:
    """(noise (n_instants, 2) [rad, rad/s], compass resolution [rad]) of one run's instruments."""
    sc, q, sg = check_sensors(name)
    out = np.zeros((max(int(n_instants), 1), 2))
    if sc > 0.0 or sg > 0.0:
        if rng is None:
            raise ValueError("noisy sensors need the run's sensor generator")
        z = rng.standard_normal(out.shape)
        out[:, 0] = math.radians(sc) * z[:, 0]
        out[:, 1] = math.radians(sg) * z[:, 1]
    return out, math.radians(q)


def measured(psi: float, r: float, n_psi: float, n_r: float, resolution: float) -> tuple[float, float]:
    """The compass and gyro readings of the true (hull + wave) heading ``psi`` and rate ``r`` (both engines)."""
    y = psi + n_psi
    if resolution > 0.0:
        y = math.floor(y / resolution + 0.5) * resolution
    return y, r + n_r
