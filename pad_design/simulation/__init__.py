"""Nonlinear simulator of the PAD with the sampled drive, and pull-out reports.

Modules: :mod:`.model` (ring, contact, mesh, shaft, loads), :mod:`.drive`
(vector control and open loop, sampled), :mod:`.integrate` (batched RK4),
:mod:`.report` (:class:`PulloutReport`), :mod:`.sweep` (pull-out maps).
"""
