"""An independent pure-numpy DEM for small-case cross-checks of the LIGGGHTS decks.

Written from Third et al. (2010) §2 and from mechanics: spheres and two-sphere clumps, the
paper's contact law or a LIGGGHTS-3.8-compatible variant, smooth or faceted rotating drum, flat or
periodic ends, lifters, velocity Verlet or Adams–Bashforth 3. See docs/numpy-engine.md.

Entry point: :func:`run` (run folder in, dumps and restart files out).
"""

from .runner import build, run
from .simulation import Simulation
from .state import Bodies, Model, State, model_from_scene

__all__ = ["run", "build", "Simulation", "Bodies", "Model", "State", "model_from_scene"]
