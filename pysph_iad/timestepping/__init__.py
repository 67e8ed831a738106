"""Time stepping: one force evaluation (:mod:`~pysph_iad.timestepping.step`), the kick-drift-kick
integrator, individual (block) time steps, and the solver on bare arrays that
:mod:`pysph_iad.lib` presents (:mod:`~pysph_iad.timestepping.arrays`)."""
