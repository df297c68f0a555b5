"""sampeff: sampling-efficiency analysis of UV parameterisations."""

__version__ = "0.1.0"
