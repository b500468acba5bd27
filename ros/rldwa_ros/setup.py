"""ament_python package of the rldwa follower node (colcon build in a ROS 2 workspace)."""

from glob import glob

from setuptools import setup

PACKAGE = "rldwa_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=[PACKAGE],
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="rldwa developers",
    description="ROS 2 wrapper of the rldwa person follower",
    license="MIT",
    entry_points={"console_scripts": [f"follower = {PACKAGE}.follower:main"]},
)
