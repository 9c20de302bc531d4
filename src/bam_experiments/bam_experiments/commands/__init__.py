"""Subcommands of the ``bam`` CLI: each module exposes ``register(subparsers)``, which adds one
subcommand whose handler (``set_defaults(func=...)``) returns the process exit code. A package
contributes its modules under the entry-point group ``bam.commands`` in its setup.py
(:mod:`bam_experiments.cli`)."""
