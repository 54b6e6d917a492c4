"""jaxflick: differentiable models of the hook/flagellum instability that triggers flicks.

Importing jaxflick switches JAX to float64 (the one global setting the package makes): the
Kirchhoff integrations, Stokeslet solves and Floquet multipliers need double precision.
"""

import jax

jax.config.update("jax_enable_x64", True)

from .params import CellBody as CellBody  # noqa: E402
from .params import Flagellum as Flagellum  # noqa: E402
from .params import Fluid as Fluid  # noqa: E402
from .params import Hook as Hook  # noqa: E402

__version__ = "0.1.0"
