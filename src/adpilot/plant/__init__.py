"""The plant layer: ship, rudder actuator, disturbances, integrators.

The ship (particulars, Clarke regressions, the linear model, the fleet), the rudder actuator, the
disturbances and the integrators.

Nothing here imports the simulator, the controllers or the experiments: the plant is a
deterministic model with its inputs (rudder, disturbance) given from outside.
"""
