"""mpsflow: a Moving Particle Semi-implicit (MPS) solver and a study of its numerical damping."""
import os as _os

# numba's OpenMP layer spins idle threads by default, which on a shared or oversubscribed machine
# makes multi-threaded runs many times slower; an explicit setting in the environment wins.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__version__ = "0.1.0"
