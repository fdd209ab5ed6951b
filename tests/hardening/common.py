"""What every hardening test shares: a good ship, the bad numbers, and the check that a command refused."""

from __future__ import annotations

from pathlib import Path

from adpilot.cli import main
from adpilot.plant.ship import PAPER_SHIP

GOOD_SHIP = {**PAPER_SHIP.to_dict(), "radius_of_gyration_m": 45.0}  # every field, the optional ones too
BAD_NUMBERS = ["0.0", "-1.0", "nan", "inf", "-inf", "1e300", "5e-324", '"big"', "true", "[1.0, 2.0]", "{ a = 1 }"]
VALID_ANYWAY = {("xg_m", "0.0"), ("xg_m", "-1.0"), ("xg_m", "5e-324")}
RESULT_FILES = ("metrics.json", "controller.toml", "summary.json", "table2.csv", "tune.json")


def toml_table(name: str, d: dict) -> str:
    def val(v):
        if isinstance(v, str) and not v.startswith(('"', "[", "{")) and v not in ("true", "false"):
            return v
        if isinstance(v, str):
            return v
        return repr(float(v)) if isinstance(v, float) else str(v)

    return f"[{name}]\n" + "".join(f"{k} = {val(v)}\n" for k, v in d.items())


def check_refused(argv: list[str], capsys, out: Path | None = None) -> str:
    rc = main(argv)
    cap = capsys.readouterr()
    assert rc == 2, (argv, rc, cap.err)
    err = cap.err
    assert err.count("\n") == 1, err
    assert err.startswith("adpilot: error:"), err
    assert "Traceback" not in err and "internal error" not in err
    assert len(err) < 700, err
    assert "wrote" not in cap.out and "trained" not in cap.out and "reproduced" not in cap.out
    if out is not None:
        for f in RESULT_FILES:
            assert not (out / f).exists(), f
    return err
