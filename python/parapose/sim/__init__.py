"""The closed-loop digital twin (``parapose.sim``): trajectories (:mod:`.trajectory`), the runs
(:mod:`.simulation`), their results (:mod:`.result`) and metrics' names and units (:mod:`.metrics`),
and the figures (:mod:`.plots`). The public names load from ``parapose``."""
