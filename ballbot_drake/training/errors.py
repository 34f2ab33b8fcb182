"""The training's one exception for bad input."""


class TrainingError(Exception):
    """A problem the user can fix (bad env id, missing checkpoint, ...): one line."""
