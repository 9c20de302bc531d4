"""Virtual-environment renderers (viscous, Coulomb, wall, free) for the BAM."""
