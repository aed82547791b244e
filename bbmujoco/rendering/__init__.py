"""Rendering: offscreen MP4 replay of runs through the MJCF scene, and plot primitives."""
