"""Nonlinear simulator of the PAD with the sampled drive, and pull-out reports.

Modules: :mod:`.model` (ring, contact, mesh, shaft, loads), :mod:`.kernel`
(the compiled numba physics and RK4; numba is imported only here), :mod:`.drive`
(vector control and open loop, sampled), :mod:`.integrate` (batched RK4),
:mod:`.report` (:class:`~.report.PulloutReport`), :mod:`.sweep` (pull-out maps).
"""
