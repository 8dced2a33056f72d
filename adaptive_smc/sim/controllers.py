"""The controllers of the comparison, by name, all over the same plant and loop.

======================= ========================================================================
``pid``                 PX4-style cascaded PID: P position → PID velocity → attitude P → rate
                        PID, with anti-windup (:mod:`~adaptive_smc.core.controllers.cascaded_pid`)
``smc``                 the sliding-mode law without adaptation, ``cascaded`` formulation
``asmc-paper``          the paper's ASMC (``paper`` formulation: Δ̂_x, Δ̂_y reach only the slack
                        inputs), NN on the velocity — flight case 3
``asmc-cascaded``       the ASMC in the ``cascaded`` formulation (Δ̂ on all three axes)
``asmc-cascaded-pos``   the same with the network on [velocity, position] (a position map, e.g.
                        of the ground effect, can be learned)
``asmc-cascaded-warm``  ``asmc-cascaded`` starting from weights learned in earlier flights:
                        the mean final weights λ̂ of :data:`TRAINING_FLIGHTS` flights of
                        ``asmc-cascaded`` on the same scenario, with seeds that follow the
                        evaluation seeds (never an evaluation seed)
======================= ========================================================================

The ASMC variants take the shipped case 3's controller section (``config/case3_wall_adaptive
.yaml``: gains, network, adaptation law) and change only what their name says; the PID takes
its defaults. Every controller's model of the vehicle is the nominal one, whatever the plant.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache

from ..core.controllers.cascaded_pid import CascadedPIDParams
from ..params.case_file import load_case
from ..resources import paper_case_files
from .batch import ControllerSpec

TRAINING_FLIGHTS = 4
"""Flights whose final weights, averaged, warm-start ``asmc-cascaded-warm``."""


@dataclass(frozen=True)
class ControllerEntry:
    """A named controller of the comparison.

    Attributes:
        name: identifier.
        description: one line for tables.
        params: the controller's parameters (one flight).
        warm_start: start from the weights learned by ``params`` in earlier flights.
    """

    name: str
    description: str
    params: ControllerSpec
    warm_start: bool = False


@cache
def controllers() -> dict[str, ControllerEntry]:
    """Every controller of the comparison by name, in table order (module docstring)."""
    asmc = load_case(paper_case_files()[2]).controller
    cascaded = replace(asmc, formulation="cascaded")
    entries = [
        ControllerEntry("pid", "PX4-style cascaded PID", CascadedPIDParams()),
        ControllerEntry("smc", "sliding mode, no adaptation (cascaded)",
                        replace(cascaded, adaptive=False)),
        ControllerEntry("asmc-paper", "the paper's ASMC", replace(asmc, formulation="paper")),
        ControllerEntry("asmc-cascaded", "ASMC, cascaded formulation", cascaded),
        ControllerEntry("asmc-cascaded-pos", "ASMC, cascaded, NN on [velocity, position]",
                        replace(cascaded, rbf=replace(cascaded.rbf, input="velocity_position"))),
        ControllerEntry("asmc-cascaded-warm",
                        f"ASMC, cascaded, warm-started from {TRAINING_FLIGHTS} earlier flights",
                        cascaded, warm_start=True),
    ]
    return {e.name: e for e in entries}

