"""Ship manoeuvring model from particulars (paper Section 4)."""

from .clarke import (
    ClarkeDerivatives,
    clarke_derivatives,
    state_space_closed_form,
    state_space_dimensional,
)
from .model import Nomoto, ShipModel, nomoto_from_state_space
from .particulars import PAPER_SHIP, ShipParticulars, load_particulars, particulars_from_mapping

__all__ = [
    "PAPER_SHIP",
    "ClarkeDerivatives",
    "Nomoto",
    "ShipModel",
    "ShipParticulars",
    "clarke_derivatives",
    "load_particulars",
    "nomoto_from_state_space",
    "particulars_from_mapping",
    "state_space_closed_form",
    "state_space_dimensional",
]
