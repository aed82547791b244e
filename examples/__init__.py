"""Worked examples: controllers written as a user writes them, outside the built-ins.

The folder installs as ``bbmujoco.examples`` (so the study's report scores them from any
folder); from the repository's folder it also imports as ``examples``.
"""
