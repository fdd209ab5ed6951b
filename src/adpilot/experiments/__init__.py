"""The experiments layer: everything that runs many simulations and keeps their results.

``sweep`` (grids × seeds on a pool or Dask) and ``store`` (runs.sqlite) are the machinery;
``paper`` and ``reproduce`` (the paper's experiments), ``benchmark`` (the fleet × manoeuvres
leaderboard), ``learning`` and ``train`` (learning from random weights), ``tune`` (PID tuning) and
``bound`` (the time-optimal bounds) are built on them. Tables and figures are drawn by
:mod:`adpilot.report` from what these store.
"""
