"""whitted: a reference-validated, educational Whitted ray tracer."""

__version__ = "0.1.0"
