"""``bam`` subcommands of bam_bringup (registered under the entry-point group ``bam.commands``)."""
