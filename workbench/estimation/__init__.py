"""Leader state estimation (docs/model.md#leader-estimation): observations, estimators, planner hypotheses.

* `observations` — constant-velocity leader track and noisy position/velocity
  observations, one rng stream per run.
* `particle_filter` — the ``filter`` estimator (bootstrap particle filter).
* `paper_model` — the ``paper`` estimator (the paper's shrinking uniform set).
* `hypotheses` — the planner's top-``n_L`` set 𝕃 and the ML hypothesis.

Everything is batched over ``R`` runs (leading axis) and deterministic per seed;
a run gives identical numbers alone or inside a batch.
"""

from workbench.estimation.hypotheses import (
    HypothesisParams,
    HypothesisSet,
    ParticleEstimator,
    hypothesis_set,
    select_hypotheses,
)
from workbench.estimation.observations import (
    SensorParams,
    constant_velocity_track,
    observation_times,
    observe,
    rng_states,
)
from workbench.estimation.paper_model import PaperModel, PaperModelParams
from workbench.estimation.particle_filter import SIGMA_FLOOR, FilterParams, ParticleFilter

__all__ = [
    "ParticleEstimator",
    "FilterParams",
    "HypothesisSet",
    "HypothesisParams",
    "PaperModel",
    "PaperModelParams",
    "ParticleFilter",
    "SIGMA_FLOOR",
    "SensorParams",
    "constant_velocity_track",
    "hypothesis_set",
    "observation_times",
    "observe",
    "rng_states",
    "select_hypotheses",
]
