"""The package's version (pyproject.toml and meson.build carry the same string)."""
__version__ = "0.1.0"
