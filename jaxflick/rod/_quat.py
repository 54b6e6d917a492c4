"""Unit-quaternion helpers, re-exported from `jaxflick.geometry` (their one home)."""

from ..geometry import qaxisangle as qaxisangle
from ..geometry import qconj as qconj
from ..geometry import qdot_from_omega as qdot_from_omega
from ..geometry import qmat as qmat
from ..geometry import qmul as qmul
from ..geometry import qnormalize as qnormalize
from ..geometry import qrotate as qrotate
