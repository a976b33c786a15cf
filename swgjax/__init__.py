"""swgjax: differentiable backlash of strain wave gears, in JAX.

Lengths in mm, angles in rad. Import enables float64 (``jax_enable_x64``): the physics
needs it.
"""

import jax as _jax

_jax.config.update("jax_enable_x64", True)

from ._backlash import PRESETS as PRESETS
from ._backlash import Backlash as Backlash
from ._backlash import backlash as backlash
from ._backlash import parse_method as parse_method
from ._backlash import tooth_angles as tooth_angles
from ._clearance import METRICS as METRICS
from ._clearance import clearance as clearance
from ._compile_cache import enable_compile_cache as enable_compile_cache
from ._design import Design as Design
from ._design import seed_design as seed_design
from ._geometry import Geometry as Geometry
from ._io import TOML_KEYS as TOML_KEYS
from ._io import design_from_dict as design_from_dict
from ._io import design_to_dict as design_to_dict
from ._io import design_to_toml as design_to_toml
from ._io import load_design as load_design
from ._io import save_design as save_design
from ._geometry import geometry as geometry
from ._positioning import POSITIONINGS as POSITIONINGS
from ._positioning import Root as Root
from ._positioning import Solver as Solver
from ._positioning import arc_length as arc_length
from ._positioning import position as position
from ._validate import valid_mask as valid_mask
from ._validate import violations as violations
from ._wave_generator import BETA_LIMIT as BETA_LIMIT
from ._wave_generator import WAVE_GENERATOR_KINDS as WAVE_GENERATOR_KINDS
from ._wave_generator import Displacement as Displacement
from ._wave_generator import displacement as displacement
from . import fem as fem
from ._sweep import SweepResult as SweepResult
from ._sweep import ToleranceResult as ToleranceResult
from ._sweep import Tolerances as Tolerances
from ._sweep import sample as sample
from ._sweep import sweep as sweep
from ._sweep import tolerance_study as tolerance_study

__version__ = "0.1.0"
