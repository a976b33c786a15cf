"""swgjax: differentiable backlash of strain wave gears, in JAX.

Lengths in mm, angles in rad. Import enables float64 (``jax_enable_x64``): the physics
needs it. The analytic pipeline is imported here; the FEM model (:mod:`swgjax.fem`), the
sweeps, the tolerance study and the CAD export (and with them scipy, matplotlib and ezdxf)
load on first use.
"""

import jax as _jax

_jax.config.update("jax_enable_x64", True)

from ._cli import _common as cli  # the command-line conventions, public for commands outside swgjax (optim)
from ._infra._lazy import lazy_attributes as _lazy_attributes
from ._backlash import Backlash as Backlash
from ._backlash import backlash as backlash
from ._backlash import reduce_angle as reduce_angle
from ._backlash import tooth_angles as tooth_angles
from ._backlash import tooth_backlash as tooth_backlash
from ._bounds import box_points as box_points
from ._bounds import check_box as check_box
from ._bounds import checked_bounds as checked_bounds
from ._clearance import clearance as clearance
from ._corrected import corrected as corrected
from ._corrected_model import Corrected as Corrected
from ._corrected_model import Correction as Correction
from ._as_built._cycle_worst import GLOBAL_TERMS as GLOBAL_TERMS
from ._as_built._cycle_worst import TOOTH_TERMS as TOOTH_TERMS
from ._as_built._cycle_worst import AsBuiltErrors as AsBuiltErrors
from ._as_built._cycle_worst import CycleSensitivity as CycleSensitivity
from ._as_built._cycle_worst import Worst as Worst
from ._as_built._cycle_worst import cycle_brute_force as cycle_brute_force
from ._as_built._cycle_worst import cycle_sensitivities as cycle_sensitivities
from ._as_built._cycle_worst import cycle_worst as cycle_worst
from ._as_built._cycle_worst import linear_overlap as linear_overlap
from ._as_built._cycle_worst import pairs_worst as pairs_worst
from ._as_built._cycle_worst import revolution_clearances as revolution_clearances
from ._coning import FaceWidth as FaceWidth
from ._coning import FaceWidthBacklash as FaceWidthBacklash
from ._coning import face_width_backlash as face_width_backlash
from ._coning import section_design as section_design
from ._conjugate import ConjugateSpace as ConjugateSpace
from ._dct import Arcs as Arcs
from ._dct import dct_arcs as dct_arcs
from ._conjugate import conjugate_space as conjugate_space
from ._infra._compile_cache import enable_compile_cache as enable_compile_cache
from ._design import FIELDS as FIELDS
from ._design import LEAF_FIELDS as LEAF_FIELDS
from ._design import MODIFICATION_FIELDS as MODIFICATION_FIELDS
from ._design import REAL_FIELDS as REAL_FIELDS
from ._design import STATIC_FIELDS as STATIC_FIELDS
from ._design import Design as Design
from ._design import seed_design as seed_design
from ._infra._distributed import Cluster as Cluster
from ._infra._distributed import initialize_distributed as initialize_distributed
from ._geometry import Geometry as Geometry
from ._geometry import geometry as geometry
from ._io import TOML_KEYS as TOML_KEYS
from ._io import design_from_dict as design_from_dict
from ._io import design_to_dict as design_to_dict
from ._io import design_to_toml as design_to_toml
from ._io import field_of_key as field_of_key
from ._io import file_label as file_label
from ._io import from_file_units as from_file_units
from ._io import key_of_field as key_of_field
from ._io import load_design as load_design
from ._io import read_toml as read_toml
from ._io import save_design as save_design
from ._io import to_file_units as to_file_units
from ._as_built._mesh_cycle import MeshCycle as MeshCycle
from ._model import KINDS as MODEL_KINDS
from ._model import corrected_from_table as corrected_from_table
from ._model import model_from_table as model_from_table
from ._model import model_kind as model_kind
from ._model import renamed_table as renamed_table
from ._modification import MIN_COEFFICIENTS as MIN_COEFFICIENTS
from ._output_backlash import ARCMIN as ARCMIN
from ._output_backlash import OutputBacklash as OutputBacklash
from ._output_backlash import cycle_grid as cycle_grid
from ._output_backlash import output_backlash as output_backlash
from ._analytic_model import METRICS as METRICS
from ._analytic_model import POSITIONINGS as POSITIONINGS
from ._analytic_model import PRESETS as PRESETS
from ._analytic_model import Analytic as Analytic
from ._analytic_model import parse_method as parse_method
from ._positioning import Field as Field
from ._positioning import Root as Root
from ._profiles import space_half_angle as space_half_angle
from ._profiles import tooth_half_angle as tooth_half_angle
from ._positioning import arc_length as arc_length
from ._positioning import nominal_field as nominal_field
from ._positioning import position as position
from ._as_built._rollers import RUNOUT_LIMIT as RUNOUT_LIMIT
from ._as_built._rollers import AsBuilt as AsBuilt
from ._as_built._rollers import RollerSolution as RollerSolution
from ._as_built._rollers import check_as_built as check_as_built
from ._as_built._rollers import ring_green as ring_green
from ._as_built._rollers import roller_displacement as roller_displacement
from ._as_built._rollers import roller_solution as roller_solution
from ._rim import DEFAULT_STRAIN_LIMIT as DEFAULT_STRAIN_LIMIT
from ._rim import check_rim_strain as check_rim_strain
from ._rim import max_rim_bending_strain as max_rim_bending_strain
from ._rim import rim_bending_strain as rim_bending_strain
from ._summary import FlankSummary as FlankSummary
from ._summary import flank_summary as flank_summary
from ._summary import interference_zones as interference_zones
from ._summary import interfering as interfering
from ._infra._units import CONTACT_TOL as CONTACT_TOL
from ._infra._units import DEG as DEG
from ._infra._units import UM as UM
from ._infra._units import integer as check_integer
from ._infra._units import known_keys as check_keys
from ._infra._units import number as check_number
from ._validate import valid_mask as valid_mask
from ._validate import violations as violations
from ._wave_generator import BETA_LIMIT as BETA_LIMIT
from ._wave_generator import WAVE_GENERATOR_KINDS as WAVE_GENERATOR_KINDS
from ._wave_generator import Displacement as Displacement
from ._wave_generator import displacement as displacement
from ._wave_generator import roller_constants as roller_constants

__version__ = "0.1.0"

_LAZY = {
    "fem": "swgjax.fem",
    "FE": "swgjax.fem._model",
    "figures": "swgjax.figures",
    "backlash_figure": "swgjax.figures",
    "export_profiles": "swgjax._cad._export",
    "read_outline": "swgjax._cad._export",
    "outline_figure": "swgjax._cad._outline_figure",
    "conjugate_figure": "swgjax.figures",
    "face_width_figure": "swgjax.figures",
    "heatmap_figure": "swgjax._sweep._figures",
    "pareto_figure": "swgjax._sweep._figures",
    "tolerance_figure": "swgjax._as_built._figure",
    "SweepResult": "swgjax._sweep",
    "ToleranceResult": "swgjax._as_built._tolerance",
    "Tolerances": "swgjax._as_built._tolerance",
    "sample": "swgjax._sweep",
    "sweep": "swgjax._sweep",
    "tolerance_study": "swgjax._as_built._tolerance",
    "Interval": "swgjax._as_built._statistics",
    "draw_tolerance_deviations": "swgjax._as_built._tolerance",
    "global_in_design_units": "swgjax._as_built._tolerance",
    "deviation_subset": "swgjax._as_built._tolerance",
    "clopper_pearson": "swgjax._as_built._statistics",
    "AsBuiltCheck": "swgjax._as_built._check",
    "as_built_check": "swgjax._as_built._check",
    "Review": "swgjax._review._review",
    "review": "swgjax._review._review",
    "ReviewSettings": "swgjax._review._checks",
    "Verdict": "swgjax._review._checks",
    "review_figure": "swgjax._review._figure",
    "wilson": "swgjax._as_built._statistics",
    "Contact": "swgjax.contact._settings",
    "Rating": "swgjax.contact._settings",
    "LoadCurve": "swgjax.contact._load",
    "Preload": "swgjax.contact._load",
    "load_curve": "swgjax.contact._load",
    "ReducedContact": "swgjax.contact._reduced",
    "reduced_contact": "swgjax.contact._reduced",
    "reduced_gaps": "swgjax.contact._reduced",
    "ReducedState": "swgjax.contact._complementarity",
    "reduced_state": "swgjax.contact._complementarity",
    "ReducedRating": "swgjax.contact._reduced_rating",
    "reduced_rating": "swgjax.contact._reduced_rating",
}
"""Public names whose modules import scipy, matplotlib, ezdxf or the FEM: loaded on first use."""


_RENAMED = {"Options": "swgjax.Analytic (the analytic clearance model; the FE model is swgjax.FE)"}

__getattr__ = _lazy_attributes(__name__, _LAZY, _RENAMED)


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
