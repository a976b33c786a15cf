"""Batched design-space sweeps and tolerance Monte Carlo (private; re-exported by swgjax).

Names load on first use, so that a command that only registers its arguments (the CLI)
does not pay for scipy.stats and the sweep machinery.
"""

import importlib as _importlib

_NAMES = {
    "SweepResult": "._run",
    "sweep": "._run",
    "SAMPLERS": "._sampling",
    "sample": "._sampling",
    "Tolerances": "._tolerance",
    "ToleranceResult": "._tolerance",
    "tolerance_study": "._tolerance",
}


def __getattr__(name):  # PEP 562
    if name not in _NAMES:
        raise AttributeError(f"module 'swgjax._sweep' has no attribute {name!r}")
    value = getattr(_importlib.import_module(_NAMES[name], __name__), name)
    globals()[name] = value
    return value
