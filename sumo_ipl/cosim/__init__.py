"""The co-simulation: one episode in SUMO (its stepper, the loop over it, its recorder), its trace file, and the
metrics of a trace."""

from .episode import OUTCOMES, Episode, episode_streams, run_episode
from .stepper import EpisodeStepper

__all__ = ["OUTCOMES", "Episode", "EpisodeStepper", "episode_streams", "run_episode"]
