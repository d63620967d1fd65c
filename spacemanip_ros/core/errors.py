"""Error family of spacemanip_ros: every error is a ``ValueError`` that names what is wrong."""

from __future__ import annotations


class SpacemanipError(ValueError):
    """Base class of every error raised by spacemanip_ros."""


class URDFError(SpacemanipError):
    """A robot description that cannot be turned into a model; names the file and link/joint."""

    def __init__(self, path: str, what: str, message: str) -> None:
        self.path = path
        self.what = what
        super().__init__(f"{path}: {what}: {message}")


class SingularBaseError(SpacemanipError):
    """The base Euler-angle parameterization (eq. 15, ZYX) is singular: second angle at ±90°."""

    def __init__(self, angle: float) -> None:
        self.angle = angle
        super().__init__(
            f"base parameterization singular: second base rotation (phi[4]) = {angle:.6f} rad "
            f"is within reach of ±pi/2; the base spatial Jacobian (eq. 62) is not invertible"
        )


class GainError(SpacemanipError):
    """Controller gains that violate a condition of Theorem 1."""


class ScenarioError(SpacemanipError):
    """A scenario file that cannot be used; names the file and field."""

    def __init__(self, path: str, field: str, message: str) -> None:
        self.path = path
        self.field = field
        super().__init__(f"{path}: {field}: {message}")


class PlantDivergedError(SpacemanipError):
    """The plant's integration diverged (singular matrix, base singularity, non-finite state)."""
