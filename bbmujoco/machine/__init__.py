"""The machine: parameters, kinematics, the analytic and MJCF models, motor, state map.

Nothing here steps a simulation.
"""
