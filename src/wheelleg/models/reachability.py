"""What the robot cannot do: the one error every model and controller raises for it."""


class Unreachable(ValueError):
    """A commanded posture, height or turn the robot cannot take; the message says why
    (which joint would leave its range, which shape would touch the ground...)."""
