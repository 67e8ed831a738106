"""Force terms: what one step evaluates, each with its contribution to dv/dt and du/dt and its
time-step limit (see :mod:`pysph_iad.physics.terms.base`). A scene's configuration picks the list:
hydro (pressure + artificial viscosity with the run's gradient scheme), self-gravity,
conduction, external forces."""
from pysph_iad.physics.terms.base import Geometry, Term, TimestepLimit  # noqa: F401
