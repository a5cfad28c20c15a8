"""The package's version: a leaf, so that a layer (io's summary.json, the CLI's --version) reads it
without importing the package root."""

__version__ = "0.1.0"
