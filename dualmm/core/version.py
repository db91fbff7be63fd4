"""The package's version: the one place it is written (pyproject.toml reads it as the distribution's,
``dualmm --version`` prints it, ``dualmm.__version__`` is it)."""

__version__ = "0.1.0"
