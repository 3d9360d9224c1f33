"""The robot (``parapose.robot``): the :class:`~parapose.robot.robot.Robot` object and its kinematics
(:mod:`.robot`), what they return (:mod:`.results`), its workspace (:mod:`.workspace`) and the
feasibility of a trajectory on it (:mod:`.feasibility`). The public names load from ``parapose``."""
