"""Joint controllers of the tail: one interface, a registry, state feedback, PID, servo model.

Import the concrete modules directly (``caranx.control.pid``, ``caranx.control.servo``,
``caranx.control.statefeedback``, ``caranx.control.tuning``); this package imports nothing
heavy on purpose.
"""
