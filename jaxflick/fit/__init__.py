"""Per-run physics and hook-stiffness fits with honest uncertainty (paper §I.A, §III.C).

The question: which hook bending stiffness makes a stability criterion explain which runs
ended in a flick? Criteria (docs/references.md, "Stiffness fits"):

- **dynamic** (this paper): run i is unstable when k_H < k_H*, k_H = EI / (M_i L_H) (§II.B)
  and k_H* the critical stiffness of its own body (§III.A, Fig 5);
- **euler** (static Euler/Greenhill buckling, Son et al. 2013): F_i/F_cr + (M_i/M_cr)^2 >= 1
  (`jaxflick.hook.euler_criterion`), or any callable `(force, torque, EI, length) -> value`.

**Likelihood.** P(flick_i) = e + (1 - 2e) sigmoid(beta m_i) in the logarithmic margin m_i,
with a fitted sharpness beta and a fixed mislabel rate e (default 0). Stiffness models:
"two" (EI_u for pre-flick runs, EI_w for post-flick runs) or "single".

**Prior.** A weak, documented prior (`Prior`): log10 EI ~ Normal(-25, 1) (the paper's order
of magnitude, §I, deliberately not the measured EI_u, EI_w), log beta ~ Normal(log 5, 1). It
makes the posterior mode finite when labels are separable; it is never reported as data.

**Identifiability.** When every pre-flick run flicked and no post-flick run did, the labels
bound EI_u from above and EI_w from below only. `fit_stiffness` reports, per stiffness, the
profile-likelihood interval (68 % and 95 %, Wilks) without that stiffness's prior, and says
"upper bound" / "lower bound" where a side is open (`ProfileInterval`); Laplace (with the
prior) and a stratified bootstrap are also available. `compare_criteria` gives the
likelihood ratio of the dynamic and the Euler fits with its standard error (Vuong).

**Per-run physics.** `hook_loads` (F_x, M_x at each run's speed, regularized Stokeslets or
the 1D model), `run_kh_star` (k_H* of each run's body, one vmapped
`jaxflick.stability.critical_kh_batch` call), `classify`, `threshold_speeds` (where a cell
reaches the Euler line and k_H = k_H*), `euler_inv_kh` (Fig 5's Euler line).

**Synthetic truth.** `synthetic_table` (labels drawn by a criterion at a known truth; the
truth goes into the CSV header, out of the fit's reach), `recovery_study` (coverage, bias).

**Gradients.** `kh_star` may be an array or a differentiable callable
`kh_star(ei_run, extra) -> (n,)` (e.g. `stability.critical_kh_batch`, implicit derivative);
gradients flow through it, never by finite differences.
"""

from ._likelihood import EI_SCALE as EI_SCALE
from ._likelihood import FitData as FitData
from ._likelihood import Prior as Prior
from ._likelihood import margins as margins
from ._likelihood import negative_log_posterior as negative_log_posterior
from ._likelihood import threshold_stiffness as threshold_stiffness
from ._loads import HookLoads as HookLoads
from ._loads import RunClasses as RunClasses
from ._loads import ThresholdSpeeds as ThresholdSpeeds
from ._loads import classify as classify
from ._loads import euler_inv_kh as euler_inv_kh
from ._loads import hook_loads as hook_loads
from ._loads import run_kh_star as run_kh_star
from ._loads import threshold_speeds as threshold_speeds
from ._profile import CriterionComparison as CriterionComparison
from ._profile import ProfileInterval as ProfileInterval
from ._profile import compare_criteria as compare_criteria
from ._recovery import RecoveryStudy as RecoveryStudy
from ._recovery import recovery_study as recovery_study
from ._stiffness import FIT_RESULTS as FIT_RESULTS
from ._stiffness import StiffnessFit as StiffnessFit
from ._stiffness import fit_stiffness as fit_stiffness
from ._synthetic import KH_SETTINGS as KH_SETTINGS
from ._synthetic import SHIPPED as SHIPPED
from ._synthetic import SyntheticTable as SyntheticTable
from ._synthetic import label_runs as label_runs
from ._synthetic import read_truth as read_truth
from ._synthetic import synthetic_csv_text as synthetic_csv_text
from ._synthetic import synthetic_table as synthetic_table

__all__ = [
    "EI_SCALE",
    "FIT_RESULTS",
    "CriterionComparison",
    "FitData",
    "HookLoads",
    "KH_SETTINGS",
    "Prior",
    "ProfileInterval",
    "RecoveryStudy",
    "RunClasses",
    "SHIPPED",
    "StiffnessFit",
    "SyntheticTable",
    "ThresholdSpeeds",
    "classify",
    "compare_criteria",
    "euler_inv_kh",
    "fit_stiffness",
    "hook_loads",
    "label_runs",
    "margins",
    "negative_log_posterior",
    "read_truth",
    "recovery_study",
    "run_kh_star",
    "synthetic_csv_text",
    "synthetic_table",
    "threshold_stiffness",
]
