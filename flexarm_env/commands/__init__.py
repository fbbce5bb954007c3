"""Subcommands of the ``flexarm`` CLI, one module each (see :mod:`flexarm_env.cli`)."""
