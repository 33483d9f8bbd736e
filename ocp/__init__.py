"""Direct collocation of the knee models, solved by IPOPT through CasADi, and replay of the optimal controls."""

from .collocation import Transcription, transcribe
from .options import CollocationOptions
from .problem import FreeTime, MaximizeFinalOutput, MaximizeIntegral, MinimizeFinalTime, OcpProblem
from .replay import ReplayReport, replay
from .solution import Solution, SolutionFileError, SolveFailed
from .solve import solve

__all__ = [
    "CollocationOptions",
    "FreeTime",
    "MaximizeFinalOutput",
    "MaximizeIntegral",
    "MinimizeFinalTime",
    "OcpProblem",
    "ReplayReport",
    "Solution",
    "SolutionFileError",
    "SolveFailed",
    "Transcription",
    "replay",
    "solve",
    "transcribe",
]
