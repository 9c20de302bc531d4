"""ament_python package bam_msgs_py: builds with colcon on the lab PC and installs with pip."""

from glob import glob
from pathlib import Path

from setuptools import find_packages, setup


def _description() -> str:
    """The one-line description, kept in package.xml only."""
    with open("package.xml", encoding="utf-8") as fh:
        return fh.read().split("<description>")[1].split("</description>")[0]


PACKAGE = "bam_msgs_py"
# The repository's config/ (every default the stack uses), two levels up, as a relative path:
# setuptools wants data files relative to this folder, where colcon and pip run setup.py.
CONFIG = "../../config"


def _config_files() -> list[str]:
    """config/*.yaml and *.xml; a build without them would start no node, so it fails here."""
    files = sorted(glob(f"{CONFIG}/*.yaml") + glob(f"{CONFIG}/*.xml"))
    if not any(Path(f).name == "controller.yaml" for f in files):
        raise SystemExit(
            f"bam_msgs_py: {Path(CONFIG).resolve()} has no controller.yaml; build "
            "from a checkout of the whole repository (config/ beside src/)"
        )
    return files


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", _config_files()),
        (f"share/{PACKAGE}/config/studies", sorted(glob(f"{CONFIG}/studies/*.yaml"))),
    ],
    install_requires=["numpy", "pyyaml"],
    zip_safe=True,
    maintainer="bam maintainers",
    maintainer_email="bam@example.org",
    description=_description(),
    license="Apache-2.0",
    python_requires=">=3.11",
    entry_points={
        "console_scripts": [],
    },
)
