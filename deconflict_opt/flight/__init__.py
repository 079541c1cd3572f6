"""Flight control: the autopilots (:mod:`.autopilot`) and the closed loop that flies a plan through them
(:mod:`.closed_loop`)."""
