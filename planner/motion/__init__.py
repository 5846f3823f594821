"""Anti-slosh motion laws without a robot (seed 001 secs. 3-4.4, seed 003 secs. 3-4).

A container motion is designed leg by leg (``laws``: poly5, modified trapezoid, double-S, the
uniform cubic B-spline through via points), filtered against its liquid's first mode
(``filters``: input shapers, the exponential filter, seed 003's IIR filters and its chain of
three FIR filters), optionally made to end at a prescribed time, tilted to follow its liquid, and
its slosh predicted by the multi-mode model and the nonlinear pendulum (``design``).
"""
