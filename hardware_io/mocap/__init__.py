"""Motion capture: rigid-body frames from a backend (:mod:`.sources`), per-robot calibration to planar rear-axle
poses (:mod:`.calibration`), and the latest pose of each robot with its age and a velocity estimate
(:mod:`.tracker`)."""
