"""The robot model: its description (:mod:`.config`), leg kinematics (:mod:`.kinematics`),
joint-command checks (:mod:`.joints`) and what a robot backend returns each frame
(:mod:`.backend`)."""
