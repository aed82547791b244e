"""The machine: parameters, linkage kinematics, the analytic model, the MJCF model, the motor
actuators and the minimal-state map. Nothing here steps a simulation.
"""
