"""The physics of the simulator: friction laws, the paper's discrete models (violin, A, B),
the modal surrogates of the continuous beam C and plate D, and the registry that names
them (:mod:`chaosmeas.sim.models.registry`). Nothing here integrates."""

from chaosmeas.sim.models.paper import (
    MAX_CONTACTS,
    StickSlipModel,
    model_a,
    model_b,
    violin_model,
)
from chaosmeas.sim.models.registry import MODELS, ModelSpec, model_spec, replace_parameter

__all__ = [
    "MAX_CONTACTS",
    "MODELS",
    "ModelSpec",
    "StickSlipModel",
    "model_a",
    "model_b",
    "model_spec",
    "replace_parameter",
    "violin_model",
]
