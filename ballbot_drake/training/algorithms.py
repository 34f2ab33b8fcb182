"""The learning algorithms ``train`` runs, by the name the config's
``algorithm`` field (``ballbot train --algorithm NAME``) gives.

Each is an ``off_policy.OffPolicyAlgorithm`` in a module of its own, with its
hyper-parameters in the TrainingConfig section its class names
(``config_section``).  A new one is its module and its line here.
"""

from ballbot_drake.training.ddpg import DDPG
from ballbot_drake.training.off_policy import OffPolicyAlgorithm
from ballbot_drake.training.sac import SAC
from ballbot_drake.training.td3 import TD3

ALGORITHMS: dict[str, type[OffPolicyAlgorithm]] = {
    "ddpg": DDPG,  # the config's ddpg section
    "td3": TD3,  # td3
    "sac": SAC,  # sac
}


def algorithm_class(name: str) -> type[OffPolicyAlgorithm]:
    """The class registered as ``name`` (KeyError if none is: the config's
    validation names the choices first)."""
    return ALGORITHMS[name]

