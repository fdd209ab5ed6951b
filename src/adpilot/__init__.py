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

from . import _compat

_compat.install()

__all__ = ["__version__"]
