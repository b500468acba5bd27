"""Dynamic Window Approach split as Nav2 DWB: trajectory generator, critics, planner."""
