"""Direct collocation of the knee models, solved by IPOPT through CasADi, and replay of the optimal controls."""

from .collocation import Transcription, transcribe
from .guess import Guess, GuessSpec, LinearGuess, SimulatedGuess, WarmStart
from .mesh import AdaptedMesh, ExplicitMesh, GradedMesh, MeshLayout, UniformMesh
from .objectives import (
    OBJECTIVES,
    Lagrange,
    MaximizeFinalOutput,
    MaximizeIntegral,
    MinimizeFinalTime,
    Objective,
    Reference,
    WeightedSum,
)
from .options import CollocationOptions, IpoptSettings
from .problem import FreeTime, OcpProblem
from .replay import ReplayReport, replay
from .schemes import LGR, SCHEMES, HermiteSimpson, Scheme, Trapezoidal, scheme_from_name
from .solution import Solution, SolutionFileError, SolveFailed, Stage
from .solve import solve

__all__ = [
    "LGR",
    "OBJECTIVES",
    "SCHEMES",
    "AdaptedMesh",
    "CollocationOptions",
    "ExplicitMesh",
    "FreeTime",
    "GradedMesh",
    "Guess",
    "GuessSpec",
    "HermiteSimpson",
    "IpoptSettings",
    "Lagrange",
    "LinearGuess",
    "MaximizeFinalOutput",
    "MaximizeIntegral",
    "MeshLayout",
    "MinimizeFinalTime",
    "Objective",
    "OcpProblem",
    "Reference",
    "ReplayReport",
    "Scheme",
    "SimulatedGuess",
    "Solution",
    "SolutionFileError",
    "SolveFailed",
    "Stage",
    "Transcription",
    "Trapezoidal",
    "UniformMesh",
    "WarmStart",
    "WeightedSum",
    "replay",
    "scheme_from_name",
    "solve",
    "transcribe",
]
