"""Compare controllers on the 90° turn with a real rudder, against the time-optimal bound.

Run: ``python examples/compare_controllers.py`` (after ``pip install -e .``).
"""

import math

from adpilot.control import make_controller
from adpilot.experiments.bound import min_time_settle_in_band
from adpilot.metrics import leg_metrics
from adpilot.plant.actuator import rudder_preset
from adpilot.plant.ship import ShipModel
from adpilot.sim.scenarios import SCENARIOS
from adpilot.simulate import simulate

ship = ShipModel()  # the paper's Table 1 ship
fast = rudder_preset("fast")  # ±35°, 7 °/s
bound = min_time_settle_in_band(ship.A, ship.B, 0.0, math.radians(90), fast.max_angle_rad, fast.max_rate_radps)
print(f"time-optimal bound for settling in ±2 %: {bound.time_s:.1f} s")
for spec in ("pid-fast", "pid-tuned", "adhdp", "parallel", "rbf"):
    res = simulate(
        make_controller(spec, ship=ship, rudder=fast), SCENARIOS["turn-90-long"], ship=ship, rudder=fast, seed=0
    )
    m = leg_metrics(res)[0]
    print(
        f"{spec:10s} settling {m['settling_time_s']:6.1f} s ({m['settling_time_s'] / bound.time_s:.2f}× bound), "
        f"overshoot {m['overshoot_pct']:.2f} %, rudder travel {m['rudder_travel_deg']:.0f}°"
    )
