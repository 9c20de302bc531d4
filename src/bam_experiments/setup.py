"""ament_python package bam_experiments: builds with colcon on the lab PC and installs with pip."""

from setuptools import find_packages, setup


def _description() -> str:
    """The one-line description, kept in package.xml only."""
    with open("package.xml", encoding="utf-8") as fh:
        return fh.read().split("<description>")[1].split("</description>")[0]


PACKAGE = "bam_experiments"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["numpy", "scipy", "matplotlib", "pyyaml", "rosbags"],
    # bam sweep / bam calibrate --executor dask-local | dask://HOST:PORT (bam_experiments.executors)
    extras_require={"dask": ["dask[distributed]"]},
    zip_safe=True,
    maintainer="bam maintainers",
    maintainer_email="bam@example.org",
    description=_description(),
    license="Apache-2.0",
    python_requires=">=3.11",
    entry_points={
        "console_scripts": [
            "bam = bam_experiments.cli:main",
        ],
        "bam.commands": [
            "analyze = bam_experiments.commands.analyze",
            "brake-lut = bam_experiments.commands.brake_lut",
            "calibrate = bam_experiments.commands.calibrate",
            "experiment = bam_experiments.commands.experiment",
            "identify = bam_experiments.commands.identify",
            "passivity-bound = bam_experiments.commands.passivity_bound",
            "pitchmap = bam_experiments.commands.pitchmap",
            "reproduce = bam_experiments.commands.reproduce",
            "sweep = bam_experiments.commands.sweep",
            "wall = bam_experiments.commands.wall",
            "zwidth = bam_experiments.commands.zwidth",
        ],
    },
)
