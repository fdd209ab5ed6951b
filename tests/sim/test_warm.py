"""The warm-up fills numba's cache: a fresh process afterwards loads the kernels instead of compiling them."""

import json
import subprocess
import sys

import pytest

from adpilot.errors import ConfigError
from adpilot.sim import compiled_available
from adpilot.sim.warm import KINDS, warm_up


def test_an_unknown_kind_is_refused_by_name():
    with pytest.raises(ConfigError, match="kinds = 'lineer'"):
        warm_up(("lineer",))


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
def test_after_the_warm_up_a_fresh_process_loads_every_kind_from_the_cache():
    warm_up()  # (the suite's session start did this already; here it is cheap)
    code = (
        "import json\nfrom adpilot.sim.warm import warm_up\nfrom adpilot.sim import compiled as c\n"
        "warm_up()\ns = c.run_kernel.stats\na = c.advance_segment.stats\n"
        "print(json.dumps([sum(s.cache_hits.values()), sum(s.cache_misses.values()),"
        " sum(a.cache_hits.values()), sum(a.cache_misses.values())]))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=600)
    hits, misses, seg_hits, seg_misses = json.loads(out.stdout.strip().splitlines()[-1])
    assert misses == 0 and seg_misses == 0, out.stdout
    assert hits == len(KINDS) and seg_hits >= 2  # one run_kernel signature per kind; the stepper's too
