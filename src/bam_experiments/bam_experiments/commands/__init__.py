"""Subcommands of the ``bam`` CLI: each module exposes ``register(subparsers)``, which adds one
subcommand whose handler (``set_defaults(func=...)``) returns the process exit code. List a new
module in ``bam_experiments.cli.COMMAND_MODULES`` to make it appear."""
