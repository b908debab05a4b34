"""Errors that say which value is impossible and why."""

from __future__ import annotations


class ParameterError(ValueError):
    """A parameter value that cannot describe a real vehicle, controller or flight.

    Attributes:
        name: the parameter, as the user would write it (``"J"``, ``"mass"``,
            ``"l1.omega_c"``).
        value: the offending value (as given).
        reason: why it is impossible, in words a student understands.
    """

    def __init__(self, name: str, value: object, reason: str) -> None:
        self.name = name
        self.value = value
        self.reason = reason
        super().__init__(f"{name} = {_short(value)}: {reason}")


class MassPropertiesError(ParameterError):
    """Mass properties that no rigid body can have."""


class InfeasibleHoverError(ParameterError):
    """A vehicle whose rotors cannot hold it in hover (too heavy, or CG too far out).

    Its message is the reason alone: the reason names the vehicle's numbers (mass, CG, the
    rotor that runs out of thrust), which reads better than the value, a whole set of mass
    properties.
    """

    def __str__(self) -> str:
        return self.reason


def _short(value: object) -> str:
    text = repr(value)
    text = " ".join(text.split())
    return text if len(text) <= 120 else text[:117] + "..."
