"""``bam`` subcommands of bam_session (registered under the entry-point group ``bam.commands``)."""
