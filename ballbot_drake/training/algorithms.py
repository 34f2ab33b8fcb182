"""The learning algorithms ``train`` runs, by the name the config's
``algorithm`` field (``ballbot train --algorithm NAME``) gives.

Each is an ``off_policy.OffPolicyAlgorithm`` in a module of its own, with its
hyper-parameters in the TrainingConfig section its class names
(``config_section``).  A new one is its module and its line here.
"""

from ballbot_drake.training.ddpg import DDPG
from ballbot_drake.training.off_policy import OffPolicyAlgorithm

ALGORITHMS: dict[str, type[OffPolicyAlgorithm]] = {
    "ddpg": DDPG,
}


def algorithm_class(name: str) -> type[OffPolicyAlgorithm]:
    """The class registered as ``name`` (KeyError if none is: the config's
    validation names the choices first)."""
    return ALGORITHMS[name]

