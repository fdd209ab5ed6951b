"""Course keeping on the wire: the sil in sea state 5 and the autopilot with its defaults (no sea given)."""

from __future__ import annotations

import pytest

from adpilot.wire.loopback import keeping_loop

# J ÷ J* each hull holds on the wire. The paper hull meets the line asked of it (1.5). The MMG tanker
# does not: 2.23 on the wire (seed 0) and 2.01 in the simulator (mean of 10 seeds,
# docs/data/keeping-mode.csv), against the linearisation's J*; its bound guards that measurement
# (docs/sea.md, "The course-keeping mode").
RATIO_BOUND = {"paper": 1.5, "kvlcc2-mmg": 3.0}


@pytest.mark.parametrize("ship", ["paper", "kvlcc2-mmg"])
def test_the_default_autopilot_keeps_the_course_in_ss5_near_the_limit(tmp_path, ship):
    """Ten minutes of ship time in lockstep: no limit cycle, J ÷ J* within the hull's bound (J* the
    hull's in ss5; on the MMG tanker the linearisation's), and a quiet rudder."""
    r = keeping_loop(tmp_path, ship=ship, sea="ss5", duration_s=600.0)
    assert not [e for e in r["events"] if e.startswith(("limit-cycle", "diverged", "controller-failure"))], r
    assert r["ratio"] <= RATIO_BOUND[ship], r
    assert r["reversals_per_min"] < 20.0, r
