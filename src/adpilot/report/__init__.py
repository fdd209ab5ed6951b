"""The reports: files and figures from results, computing nothing of the simulation.

:mod:`.runs` (one run's files), :mod:`.figures` (draw only), :mod:`.reproduce` and :mod:`.claims`
(the paper's tables, figures and claims), :mod:`.leaderboard` (the benchmark's tables and heat
maps), :mod:`.bound_report`, :mod:`.tune_report`, :mod:`.trials_report`. Nothing here imports the
simulator or the experiments.
"""
