"""The singularity atlas outside the browser: ``fi-demo atlas`` and its PNG, CSV and JSON.

The math is :mod:`fi_core.singularity_atlas`; this package only reads a robot, draws and writes.
"""
