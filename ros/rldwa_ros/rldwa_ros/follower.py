"""``ros2 run rldwa_ros follower [--params FILE] [--ros-args ...]``: the rldwa follower node."""

import sys


def main() -> int:
    """Run ``rldwa ros2`` with this process's arguments (launch appends ``--ros-args ...``)."""
    from rldwa.cli import main as rldwa_main

    return rldwa_main(["ros2", *sys.argv[1:]])


if __name__ == "__main__":
    sys.exit(main())
