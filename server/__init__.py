"""QuatLab's server: the REST API, the renderer and the live view."""

__version__ = "0.1.0"
