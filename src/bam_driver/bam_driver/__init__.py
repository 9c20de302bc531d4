"""Hardware driver (CAN) and simulated BAM for the Brake Actuated Manipulator."""
