"""An action in normalised units, [-1, 1] per component, and the same action in
an environment's Box [low, high]: the policies act in the former
(``policy_file.Policy``, the training algorithms), the environments take the
latter.

NumPy only: the training env's own process (``training/remote_env.py``) scales
the actions it takes without importing torch.
"""

import numpy as np


def scale_action(unit_action: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """[-1, 1] -> [low, high]."""
    return low + 0.5 * (np.asarray(unit_action) + 1.0) * (high - low)


def unscale_action(action: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """[low, high] -> [-1, 1]."""
    return 2.0 * (np.asarray(action) - low) / (high - low) - 1.0
