"""The physics of a step: equations of state (ideal, tabulated), self-gravity, and the force
terms (:mod:`~pysph_iad.physics.terms`: hydro, gravity, conduction, external forces)."""
