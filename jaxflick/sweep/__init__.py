"""Parameter sweeps sharded over devices and hosts, resumable, written as CSV + JSON.

A sweep evaluates one registered *quantity* at every point of a grid (`grid`: the outer
product of 1-D axes) or a table (`table`: one row per point, e.g. one row per imaged cell)
of parameters in SI units (`PARAMETERS`: body length and width, flagellum geometry, k_H or
the hook's EI and length, motor torque, swimming speed, ...). Quantities (`QUANTITIES`):

- `"kh_star"`: critical hook stiffness k_H* of the rigid-flagellum swimmer
  (`stability.critical_kh_batch`, paper §III.A) for each body and flagellum geometry;
- `"hook_loads"`: axial hook force F_x and torque M_x of a forward run at a swimming speed
  (`stokes.loads_at_speed` or the 1D model `rft.loads_at_speed`, paper §I.A);
- `"end_angles"`: polar angles of the hook end tangent (`hook.end_angles`, Eq 3, Fig 2);
- `"coupled_kh_star"`: onset k_H** of the coupled body + hook + flagellum swimmer
  (`flick.critical_kh`, beyond the paper), the turning rate of its growing mode and the
  rigid-flagellum k_H* of the same discretization, one onset search per distinct geometry
  in `prepare` (long: use `chunk_size=1`).

A new quantity is added with
`register(Quantity(...))`: a host-side `prepare` (per-point inputs, e.g. resistance matrices,
computed only for the points of this process) and a traceable `compute` over a batch of
points returning its outputs and a result code per point.

**How it runs.** The points are cut into chunks of `chunk_size` (bounding memory). Each chunk
is padded to a fixed size, a multiple of the device count (all hosts' devices after
`initialize_distributed`), and cut into one contiguous block per process. A process lays its
block out along a 1-D `jax.sharding.Mesh` of its own devices with `NamedSharding(mesh,
P("points"))`; the vmapped `compute` is `jax.jit`-compiled with that sharding for inputs and
outputs, so XLA's SPMD partitioner gives each device its slice of the block (the vmapped
loops' stopping tests are reduced across the process's devices: each iterates until the
slowest point of the block is done, finished points frozen). No collective crosses hosts
while the loops run: the blocks are gathered once per chunk
(`multihost_utils.process_allgather`). `jax.shard_map` is not used: equinox's closure
conversion inside the optimistix/lineax solves of `kh_star` rejects the manual-axis types
shard_map gives its arguments. `prepare` runs on the host, per process and only for the rows
of its own block: closed-form and resistive-force matrices in one vmapped call,
regularized-Stokeslet solves in a host loop over distinct geometries (each cached on disk by
`jaxflick.stokes`). Per-point results do not depend on how points are split over devices or
processes (tested to 1e-12 for 1, 2 and 4 devices and for 2 processes).

**Resuming.** With `out_dir`, every finished chunk is written at once to
`out_dir/chunks/` (an `.npz` keyed by the quantity, its options, the chunk's points and a
hash of the jaxflick sources, `_cache.code_hash`); a rerun with the same settings loads the
finished chunks and computes only the missing ones. Then `results.csv` (one row per point:
index, parameters, outputs, `status`, `reason`) and `settings.json` are written.

**Bad input** raises `ValueError` before any computation, naming the first invalid point.
A point whose computation fails (no crossing of the unit circle, no convergence, a
non-finite result) gets NaN outputs, `status = failed` and the reason; the others are kept.
"""

from . import _coupled  # noqa: F401  (registers the "coupled_kh_star" quantity)
from ._engine import SweepResult as SweepResult
from ._engine import initialize_distributed as initialize_distributed
from ._engine import sweep as sweep
from ._points import OUTPUTS as OUTPUTS
from ._points import PARAMETERS as PARAMETERS
from ._points import Points as Points
from ._points import grid as grid
from ._points import read_table as read_table
from ._points import table as table
from ._quantities import QUANTITIES as QUANTITIES
from ._quantities import Quantity as Quantity
from ._quantities import register as register

__all__ = [
    "OUTPUTS",
    "PARAMETERS",
    "QUANTITIES",
    "Points",
    "Quantity",
    "SweepResult",
    "grid",
    "initialize_distributed",
    "read_table",
    "register",
    "sweep",
    "table",
]
