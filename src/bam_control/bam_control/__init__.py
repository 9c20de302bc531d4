"""Interaction controller with friction and gravity compensation for the Brake Actuated
Manipulator.
"""
