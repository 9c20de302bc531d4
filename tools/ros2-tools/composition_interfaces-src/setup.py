from setuptools import setup

setup(name="composition_interfaces", version="0.0.0+placeholder", packages=["composition_interfaces"],
      description="import-time placeholder for ROS 2 composition_interfaces (tests only)")
