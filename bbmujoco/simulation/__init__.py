"""Simulation: plants (MuJoCo, analytic, linear) behind one interface, batched plants, the
closed loop with its sensors, noise and reference, and run files.
"""
