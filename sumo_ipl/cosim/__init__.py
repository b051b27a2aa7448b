"""The co-simulation: one episode in SUMO (the loop, its recorder), its trace file, and the metrics of a trace."""

from .episode import OUTCOMES, Episode, episode_streams, run_episode

__all__ = ["OUTCOMES", "Episode", "episode_streams", "run_episode"]
