"""liggghts_drum: rotating-drum DEM with LIGGGHTS and an independent numpy engine."""

__version__ = "0.1.0"
