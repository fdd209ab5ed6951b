"""The plant layer: ship, rudder actuator, sea, instruments, integrators.

The ship (:mod:`.ship`: particulars, Clarke regressions, the linear model, the fleet, the MMG and
Abkowitz hulls), the rudder actuator (:mod:`.actuator`), the disturbances (:mod:`.disturbance`:
white noise and steps; :mod:`.sea`: waves, wind and current, and every disturbance preset), the
instruments (:mod:`.sensors`) and the integrators (:mod:`.integrate`).

Nothing here imports the simulator, the controllers or the experiments: the plant is a
deterministic model with its inputs (rudder, disturbance) given from outside.
"""
