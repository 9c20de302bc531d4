"""ament_python package bam_bringup: builds with colcon on the lab PC and installs with pip."""

from glob import glob

from setuptools import find_packages, setup


def _description() -> str:
    """The one-line description, kept in package.xml only."""
    with open("package.xml", encoding="utf-8") as fh:
        return fh.read().split("<description>")[1].split("</description>")[0]


PACKAGE = "bam_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        # `ros2 launch bam_bringup <file>` looks here.
        (f"share/{PACKAGE}/launch", sorted(glob("launch/*.launch.py"))),
    ],
    install_requires=["pyyaml"],
    zip_safe=True,
    maintainer="bam maintainers",
    maintainer_email="bam@example.org",
    description=_description(),
    license="Apache-2.0",
    python_requires=">=3.11",
    entry_points={
        "console_scripts": [
            "task = bam_bringup.task_node:main",
            "container = bam_bringup.container:main",
        ],
        "bam.commands": [
            "config-doc = bam_bringup.commands.config_doc",
            "demo = bam_bringup.commands.demo",
            "study = bam_bringup.commands.study",
        ],
        # `ros2 launch` without a sourced workspace: one line, exit 2 (bam_bringup.launch_check)
        "ros2launch.option": ["bam_ament_index = bam_bringup.launch_check:AmentIndexCheck"],
    },
)
