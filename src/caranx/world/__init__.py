"""The pool world: geometry, the world file, sensors, contact, behaviours, camera, simulation.

Import the submodules directly (``from caranx.world.pool import load_world``); nothing heavy is
imported here.
"""
