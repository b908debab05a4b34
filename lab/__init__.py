"""l1lab: a teaching lab for quadrotor control in the presence of unknown mass properties.

The package follows the thesis chapters:

- ``lab.model``    the 6-DOF rigid-body model with offset CG and full inertia (Ch. 4)
- ``lab.analysis`` load limits, observability, L1 norms and closed-loop L1 quantities (Ch. 4-6)
- ``lab.control``  onboard controller, baseline controller, L1 adaptive control (Ch. 6-7)
- ``lab.sim``      the fixed-step simulation loop, sensors, scenarios, results (Ch. 7)
- ``lab.app``      the browser lab (the only place viser is imported)
"""

from pathlib import Path as _Path

from lab import _numba_cache

__version__ = "0.1.0"

#: the directory of the compiled loop's cache (keyed on the compiled sources)
NUMBA_CACHE_DIR = _numba_cache.configure(_Path(__file__).parent)
