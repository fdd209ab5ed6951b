"""adpilot: learning-based heading control of unmanned surface vessels.

An implementation of Huang et al. (2019), "Adaptive navigating control based on the parallel
action-network ADHDP method for unmanned surface vessel", with a ship model from particulars,
classical and learning controllers, the paper's experiments and honest baselines.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
