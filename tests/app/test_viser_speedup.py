"""The lab's faster viser property casting gives what viser's own gives, for every kind
of value the lab assigns (arrays of each dtype, colours, tuples of arrays, plain values)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from lab.app.viser_speedup import cast_value_recursive, original_cast

CASES = [
    (npt.NDArray[np.float64], [1, 2, 3], "data"),
    (npt.NDArray[np.float32], np.arange(6.0).reshape(2, 3), "points"),
    (npt.NDArray[np.float16], (0.5, 1.5), "scale"),
    (npt.NDArray[np.uint8], np.array([255, 0, 10]), "color"),
    (npt.NDArray[np.uint8], np.full((4, 3), 0.5), "colors"),
    (npt.NDArray[np.uint8], np.zeros(3, dtype=np.uint8), "mask"),
    (tuple[npt.NDArray[np.float64], ...], (np.arange(3), [4, 5, 6]), "data"),
    (str, "**text**", "_markdown"),
    (bool, True, "disabled"),
    (tuple[float, float, float], (1.0, 2.0, 3.0), "position"),
]


class Visers:
    _cast_value_recursive = original_cast


class Labs:
    _cast_value_recursive = cast_value_recursive


@pytest.mark.parametrize(("hint", "value", "name"), CASES)
def test_the_cast_equals_visers_own(hint, value, name) -> None:
    want = Visers()._cast_value_recursive(hint, value, name)
    got = Labs()._cast_value_recursive(hint, value, name)
    assert type(got) is type(want)
    if isinstance(want, tuple):
        assert len(got) == len(want)
        for a, b in zip(got, want, strict=True):
            assert np.array_equal(a, b) and np.asarray(a).dtype == np.asarray(b).dtype
    elif isinstance(want, np.ndarray):
        assert got.dtype == want.dtype and np.array_equal(got, want)
    else:
        assert got == want


def test_the_lab_installs_it() -> None:
    from viser._assignable_props_api import AssignablePropsBase

    import lab.app.server  # noqa: F401  (installs it)

    assert AssignablePropsBase._cast_value_recursive is cast_value_recursive
