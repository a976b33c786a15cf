"""Batched design-space sweeps and tolerance Monte Carlo (private; re-exported by swgjax)."""

from ._run import SweepResult as SweepResult
from ._run import sweep as sweep
from ._sampling import SAMPLERS as SAMPLERS
from ._sampling import sample as sample
from ._tolerance import Tolerances as Tolerances
from ._tolerance import ToleranceResult as ToleranceResult
from ._tolerance import tolerance_study as tolerance_study
