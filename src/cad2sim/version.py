"""The one place the version is defined: the package, its metadata and generated headers."""

__version__ = "0.1.0"
