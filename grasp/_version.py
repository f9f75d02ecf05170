"""The version of grasp (one home: the package, the JSON records and the CLI read it here)."""

__version__ = "0.1.0"
