"""The MJCF files of the machine (``ballbeam.xml``) and its scene (``scene.xml``).

This folder sits at the top of the repository so that MuJoCo's viewer opens the files as
they are; the package installs it as ``bbmujoco.mjcf``, package data beside the code.
"""
