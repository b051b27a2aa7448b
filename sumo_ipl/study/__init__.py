"""Studies: many paired episodes, run in parallel (processes or a Dask cluster), resumable, summarised."""

from .config import StudyConfig, load_config
from .runner import run_study

__all__ = ["StudyConfig", "load_config", "run_study"]
