"""mpsflow: a Moving Particle Semi-implicit (MPS) solver and a study of its numerical damping."""
__version__ = "0.1.0"
