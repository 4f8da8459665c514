"""Quasistatic pushing mechanics: friction cones, the composite wrench cone, the
ellipsoidal limit surface, the motion cone (stable set) and the car's turning-radius
limit while pushing.  Independent of :mod:`pushr` (it must not import it)."""
