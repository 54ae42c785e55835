"""matplotlib figures (imported lazily, never on the fast path).

Submodules: :mod:`pad_design.plotting.loop` (Bode, Nyquist and step responses of
a tuning result) and :mod:`pad_design.plotting.pullout` (pull-out figures).
Import the submodule you need; this package imports nothing itself.
"""
