"""The physics of the simulator: friction laws, the paper's discrete models (violin, A, B)
and the modal surrogates of the continuous beam C and plate D. Nothing here integrates."""

from chaosmeas.sim.models.paper import (
    MAX_CONTACTS,
    StickSlipModel,
    model_a,
    model_b,
    replace_parameter,
    violin_model,
)

__all__ = [
    "MAX_CONTACTS",
    "StickSlipModel",
    "model_a",
    "model_b",
    "replace_parameter",
    "violin_model",
]
