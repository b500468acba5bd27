"""Navigation: costmap, global path to the person, path truncation and the DWA local planner."""
