"""Force objects: each a frozen dataclass of arrays plus module-level njit kernels,
registered with ``protocol`` (see there for what a force provides)."""

from .air import AirDrag
from .altitude import AltitudeSprings
from .drag import Drag
from .fields import Attractor, Vortex, Wind
from .gravity import Gravity
from .mouse import MouseSprings
from .protocol import Force
from .python import PythonForces, is_builtin
from .springs import Springs
from .volume import VolumeSprings

__all__ = ["AirDrag", "AltitudeSprings", "Force", "Gravity", "Drag", "MouseSprings", "PythonForces", "Springs", "Wind",
           "Vortex", "Attractor", "VolumeSprings", "is_builtin"]
