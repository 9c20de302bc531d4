"""Experiments, the trajectory task, analysis and the `bam` command line for the Brake Actuated
Manipulator.
"""
