"""What the paper published (Huang et al. 2019): its Table 2, the metrics it names, its figures.

Data, no code: the layer below both ``adpilot.experiments`` (which runs the paper's experiments)
and ``adpilot.report`` (which sets the results beside these numbers).
"""

from __future__ import annotations

__all__ = ["FIGURES", "PAPER_COLUMN", "PAPER_TABLE2", "TABLE2_METRICS"]

#: The paper's Table 2 (S1, paper mode): controller label → metric → value.
PAPER_TABLE2: dict[str, dict[str, float]] = {
    "pid": {
        "max_response_deg": 111.1079,
        "overshoot_pct": 23.29,
        "delay_time_s": 2.1400,
        "rise_time_s": 5.4600,
        "peak_time_s": 10.8650,
        "settling_time_s": 22.5850,
    },
    "parallel": {
        "max_response_deg": 90.0,
        "overshoot_pct": 0.0,
        "delay_time_s": 7.5535,
        "rise_time_s": 23.9995,
        "peak_time_s": 23.9995,
        "settling_time_s": 16.3405,
    },
}

#: Which paper column a controller label corresponds to.
PAPER_COLUMN = {"pid-paper": "pid", "parallel": "parallel", "parallel-paper": "parallel"}

TABLE2_METRICS = (
    "max_response_deg",
    "overshoot_pct",
    "delay_time_s",
    "rise_time_s",
    "peak_time_s",
    "settling_time_s",
)


#: figure name → (scenario by mode, controller labels, title)
FIGURES: dict[str, tuple[dict[str, str], tuple[str, ...], str]] = {
    "fig5": (
        {"paper": "turn-90", "realistic": "turn-90-long"},
        ("pid-paper", "pid-fast", "pid-tuned", "parallel", "parallel-paper"),
        "Fig. 5: 90° course change, PID vs parallel action-network ADHDP",
    ),
    "fig6": (
        {"paper": "narrow-river", "realistic": "narrow-river-long"},
        ("pid-paper", "pid-fast", "pid-tuned", "parallel", "parallel-paper"),
        "Fig. 6: narrow-river sequence, PID vs parallel action-network ADHDP",
    ),
    "fig7": (
        {"paper": "narrow-river", "realistic": "narrow-river-long"},
        ("adhdp", "adhdp-paper", "parallel"),
        "Fig. 7: narrow-river sequence, ADHDP alone vs parallel action-network ADHDP",
    ),
}
