"""optim: gradient-based design optimization of strain wave gears on top of ``swgjax``.

The default study moves w0*, β, h_a* and α inside bounds so that the working-flank backlash
is uniform over a fixed working zone of engaged teeth and free of interference
(docs/optim.md). Example::

    import swgjax, optim
    config = optim.config_from_dict({})           # the default study on the seed design
    result = optim.optimize(*config)
    print(result.terms, result.to_toml())
"""

from ._config import STARTS as STARTS
from ._config import Config as Config
from ._config import objective_model as objective_model
from ._config import config_from_dict as config_from_dict
from ._config import conjugate_start as conjugate_start
from ._config import load_config as load_config
from ._driver import OPTIMIZERS as OPTIMIZERS
from ._driver import REASONS as REASONS
from ._driver import Limits as Limits
from ._driver import Settings as Settings
from ._driver import State as State
from ._driver import Trace as Trace
from ._driver import evaluate as evaluate
from ._driver import init as init
from ._driver import run as run
from ._driver import step as step
from ._load import Load as Load
from ._load import load_ratings as load_ratings
from ._load import load_check as load_check
from ._load import load_terms as load_terms
from ._load import margin as margin
from ._objective import DEFAULT_CHANCE_WEIGHT as DEFAULT_CHANCE_WEIGHT
from ._objective import DEFAULT_WEIGHTS as DEFAULT_WEIGHTS
from ._objective import analytic_counterpart as analytic_counterpart
from ._objective import design_terms as design_terms
from ._terms import LOAD_TERMS as LOAD_TERMS
from ._terms import TERMS as TERMS
from ._objective import between_angles as between_angles
from ._objective import between_clearances as between_clearances
from ._objective import Objective as Objective
from ._objective import objective_terms as objective_terms
from ._objective import objective_value as objective_value
from ._robust import ROBUST_TERMS as ROBUST_TERMS
from ._robust import Robust as Robust
from ._robust import crn_errors as crn_errors
from ._robust import crn_summary as crn_summary
from ._robust import gear_worst as gear_worst
from ._robust import robust_terms as robust_terms
from ._robust import sample_teeth as sample_teeth
from ._robust import smoothed_probability as smoothed_probability
from ._terms import rim_stress as rim_stress
from ._terms import teeth_terms as teeth_terms
from ._optimize import FEStage as FEStage
from ._optimize import describe as describe
from ._optimize import Loss as Loss
from ._optimize import as_data as as_data
from ._optimize import optimize as optimize
from ._optimize import worst_clearance as worst_clearance
from ._result import Result as Result
from ._result import Runs as Runs
from ._result import Stage as Stage
from ._space import COEFFICIENT_KEYS as COEFFICIENT_KEYS
from ._space import DEFAULT_BOUNDS as DEFAULT_BOUNDS
from ._space import VARIABLES as VARIABLES
from ._space import Space as Space
from ._space import check_bounds as check_bounds
from ._space import coefficient_bounds as coefficient_bounds
from ._space import coefficient_patterns as coefficient_patterns
from ._space import make_space as make_space
from ._teeth import Teeth as Teeth
from ._teeth import teeth as teeth
from ._verify import VERIFY_MODEL as VERIFY_MODEL
from ._verify import Between as Between
from ._verify import between_teeth as between_teeth
from ._verify import Verification as Verification
from ._verify import fe_verify as fe_verify
from ._verify import verify as verify
