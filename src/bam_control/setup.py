"""ament_python package bam_control: builds with colcon on the lab PC and installs with pip."""

from setuptools import find_packages, setup


def _description() -> str:
    """The one-line description, kept in package.xml only."""
    with open("package.xml", encoding="utf-8") as fh:
        return fh.read().split("<description>")[1].split("</description>")[0]


PACKAGE = "bam_control"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["numpy", "scipy"],
    # the batch engine compiles bam_control.kernel's laws with it; without it they run interpreted
    extras_require={"numba": ["numba"]},
    zip_safe=True,
    maintainer="bam maintainers",
    maintainer_email="bam@example.org",
    description=_description(),
    license="Apache-2.0",
    python_requires=">=3.11",
    entry_points={
        "console_scripts": [
            "controller = bam_control.controller_node:main",
        ],
    },
)
