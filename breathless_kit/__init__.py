"""breathless-kit: choreography for a UR5e that dances with a human."""
__version__ = "0.1.0"
