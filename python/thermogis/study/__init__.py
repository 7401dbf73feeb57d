"""The flight-configuration study: the seed's five experiments on simulated districts."""

from __future__ import annotations

from .experiments import SEED_EXPERIMENTS, Experiment, parse_experiment
from .run import recommend, run_experiment, run_study

__all__ = ["SEED_EXPERIMENTS", "Experiment", "parse_experiment", "recommend", "run_experiment",
           "run_study"]
