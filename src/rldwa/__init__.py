"""rldwa: person following with an omnidirectional robot (RL-DWA).

The linear velocities (vx, vy) come from a Dynamic Window Approach local planner that follows a
collision-free path toward the person; the yaw rate omega comes from a Soft Actor-Critic policy that
keeps the person in the camera's view. See ``DESIGN.md`` for the pipeline and package layout.
"""

from rldwa.errors import RldwaError

__all__ = ["RldwaError", "__version__"]
__version__ = "0.1.0"
