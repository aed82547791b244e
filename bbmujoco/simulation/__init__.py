"""Simulation: plants behind one interface, batched plants, the closed loop, run files.

The MuJoCo, analytic and linear plants; the loop with its sensors, noise and reference.
"""
