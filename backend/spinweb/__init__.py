"""spinweb: spin deployment of square space webs from a hub driven by a feedback torque."""

__version__ = "0.1.0"

__all__ = ["__version__"]
