"""Worlds: occupancy grids (ROS map_server maps) and scenarios."""

from rldwa.world.grid import OccupancyGrid

__all__ = ["OccupancyGrid"]
