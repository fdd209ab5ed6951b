"""The rows of ``benchmarks/run.py``, one module per family (engine, experiments, mpc, wire, training)."""
