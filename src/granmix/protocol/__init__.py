"""The experiment protocol, once for every cell and engine (docs/protocol.md).

Free of numba and pydantic (an import-linter contract keeps it so): the LAMMPS ranks import it
as they are. :class:`ProtocolSpec` describes a run's protocol, :class:`Driver` is what a cell on
an engine offers it, :class:`ProtocolRun` runs it, :class:`ProtocolResult` is what it measured
(the engine-independent half of run.json), :data:`ENGINES` declares what each engine honours.
"""

from granmix.protocol.capabilities import ENGINES, Capabilities, refusal
from granmix.protocol.driver import Driver
from granmix.protocol.machine import ProtocolRun
from granmix.protocol.result import ProtocolResult
from granmix.protocol.spec import ProtocolSpec, inertial_time

__all__ = ["ENGINES", "Capabilities", "Driver", "ProtocolResult", "ProtocolRun",
           "ProtocolSpec", "inertial_time", "refusal"]
