"""Errors that say which value is impossible and why."""

from __future__ import annotations

import reprlib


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

    def __reduce__(self) -> tuple[object, ...]:
        # as it is, whatever its kind's constructor takes: an error raised in a pool worker
        # travels back to the parent process pickled (the default would call __init__ with
        # the message alone, fail, and break the pool)
        return (_rebuild, (type(self), self.args, dict(self.__dict__)))


def _rebuild(cls: type[ParameterError], args: tuple, state: dict) -> ParameterError:
    err = cls.__new__(cls, *args)
    err.args = args
    err.__dict__.update(state)
    return err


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


class InputFileError(ParameterError):
    """A mistake in a file the lab reads (scenario, lesson, airframe, drawn vehicle).

    Its message is one line: the file, the key's line where it can be found, the key path,
    the value and the reason, then how many more mistakes the file has and where::

        flight.toml, line 3: vehicle.mass = -1: must be > 0 kg (and 1 more: rates.log)

    Attributes:
        path: the file, as the user named it.
        line: the key's line in the file (1-based), or None where it cannot be found.
        more: the key paths of the file's other mistakes.
    """

    def __init__(
        self,
        path: str,
        key: str,
        value: object,
        reason: str,
        line: int | None = None,
        more: tuple[str, ...] = (),
    ) -> None:
        super().__init__(key, value, reason)
        self.path, self.line, self.more = path, line, tuple(more)
        where = f"{path}, line {line}" if line else path
        what = key if value is NO_VALUE else f"{key} = {_short(value)}"
        text = f"{where}: {what}: {reason}"
        if self.more:
            shown = ", ".join(self.more[:3]) + (", ..." if len(self.more) > 3 else "")
            text += f" (and {len(self.more)} more: {shown})"
        self.args = (text,)

    def __str__(self) -> str:
        return str(self.args[0])


class _NoValue:
    def __repr__(self) -> str:
        return "<no value>"


#: the ``value`` of a mistake that has none to show (a missing key, an unreadable file)
NO_VALUE = _NoValue()


#: how much of a value a message shows: nested containers and long texts are cut short, so
#: a value nested a thousand levels deep (or a megabyte long) still prints as one short line
_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxdict, _REPR.maxlist, _REPR.maxtuple = 3, 6, 6, 6
_REPR.maxstring, _REPR.maxother = 80, 80


def _short(value: object) -> str:
    """``value`` as one short line of text: its repr (control characters escaped, as repr
    does), nesting and length cut, whitespace runs folded (a NumPy matrix is one line)."""
    try:
        text = _REPR.repr(value)
    except Exception:  # a value whose repr fails still makes a message
        text = f"<{type(value).__name__}>"
    text = " ".join(text.split())
    return text if len(text) <= 120 else text[:117] + "..."
