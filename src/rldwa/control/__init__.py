"""Control: what runs on the robot.

The NumPy yaw policy (:mod:`~rldwa.control.policy`) and its observation
(:mod:`~rldwa.control.observation`), the heading controllers (:mod:`~rldwa.control.heading`),
the person estimate (:mod:`~rldwa.control.target`), the :class:`PersonFollower`
(:mod:`~rldwa.control.follower`) and the controller registry with ``make_follower``
(:mod:`~rldwa.control.controllers`). Nothing here imports the simulator, ``rl/``, ``eval/``,
gymnasium, torch or matplotlib.
"""
