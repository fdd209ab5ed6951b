"""adpilot: learning-based heading control of unmanned surface vessels.

An implementation of Huang et al. (2019), "Adaptive navigating control based on the parallel
action-network ADHDP method for unmanned surface vessel", with a ship model from particulars,
classical and learning controllers, the paper's experiments and honest baselines.

The package is layered, from the physics up; each layer imports only the layers before it:

- :mod:`adpilot.plant`: ship, actuator, disturbance, integration (deterministic physics);
- :mod:`adpilot.control`: the controllers;
- :mod:`adpilot.sim`: scenarios, the run specification and the two engines;
- :mod:`adpilot.experiments`: sweeps, the store, reproduction, benchmark, learning, tuning, bounds;
- :mod:`adpilot.report`: tables and figures from stored results;
- :mod:`adpilot.cli`: one module per command.

``errors``, ``config``, ``io`` and ``metrics`` are shared by all of them. The one import against
the grain: :mod:`adpilot.report` reads the paper's data (``experiments.paper``) and the bound's
result type (``experiments.bound``), while the experiments call the report to write their tables.
"""

__version__ = "0.1.0"

import os as _os
import sys as _sys

# One BLAS thread per process unless the user says otherwise: adpilot's matrices are 3×3 to 30×30,
# where a threaded BLAS only adds synchronisation, and its many processes (sweeps, the benchmark,
# a test run's workers) would oversubscribe the cores (measured: scipy's expm of a 5×5 matrix
# 0.72 ms with the default threads at load 10 on 2 cores, 0.06 ms with one). Only before NumPy is
# first imported (it reads these once); a program that imported NumPy first keeps its own setting.
if "numpy" not in _sys.modules:
    for _k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        _os.environ.setdefault(_k, "1")

from . import _compat

_compat.install()

__all__ = ["__version__"]
