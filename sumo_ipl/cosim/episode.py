"""One co-simulation episode, run to its end: :func:`run_episode`, a loop over
:class:`~sumo_ipl.cosim.stepper.EpisodeStepper`.

Every ``decision_period_s`` both drivers see the paper's x = (d_H, d_R, v_H, v_R) and the history h_t^k
of the last k realised (a_R, a_H) pairs; their accelerations are held over the period and applied
every SUMO step. The loop itself (observe, decide, apply, record) and the :class:`Episode` it returns
are :mod:`sumo_ipl.cosim.stepper`'s, re-exported here.
"""

from __future__ import annotations

from typing import Sequence

from ..humans.base import HumanDriver
from ..planners.base import Planner
from ..world.scenario import InitialState, Scenario
from ..world.sumo import Sumo
from .stepper import (LANE_SWITCH_REQUEST_M, NEAR_RADIUS_M, OUTCOMES, Episode, EpisodeStepper, OnDecision,
                      episode_streams)

__all__ = ["LANE_SWITCH_REQUEST_M", "NEAR_RADIUS_M", "OUTCOMES", "Episode", "episode_streams", "run_episode"]


def run_episode(scenario: Scenario, planner: Planner, human: HumanDriver, *, setting: str = "safe",
                intention: str | Sequence[str] = "random", seed: int = 0, initial: InitialState | None = None,
                sim: Sumo | None = None, sumo_args: tuple[str, ...] = (), ssm: bool = False,
                on_decision: OnDecision | None = None, warmup_s: float = 0.0) -> Episode:
    """Run one episode in SUMO and return it.

    Every human of the scenario (``Scenario.pairs``) is driven by its own copy of ``human``, with its
    own random stream and intention: ``intention`` is one name for all of them, ``random`` (each drawn
    with probability 1/2), or one name per human. ``sim`` reuses a running SUMO (one per process; it is
    left running for the next episode, as is the one made here when ``sim`` is not given);
    ``sumo_args`` are extra SUMO options; ``ssm`` adds SUMO's own TTC (its SSM device) as the trace
    column ``ssm_ttc_s`` (SUMO is closed after the episode, so that the device writes its output);
    ``on_decision`` is called after every decision (e.g. to colour the cars in sumo-gui); ``warmup_s``
    runs the route file's other demand that long before the cars are inserted into it (docs/episodes.md,
    "Traffic around the ego: warm-up").
    """
    # (the Sumo is passed in, so that closing the stepper leaves it running for the next episode)
    stepper = EpisodeStepper(scenario, planner, human, sim=sim or Sumo(), sumo_args=sumo_args, ssm=ssm,
                             on_decision=on_decision, warmup_s=warmup_s)
    with stepper:
        stepper.reset(seed, setting=setting, intention=intention, initial=initial)
        return stepper.run()
