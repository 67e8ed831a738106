"""Domain decomposition for runs across ranks: Peano-Hilbert keys of the particles
(:mod:`~pysph_iad.parallel.hilbert`) and domains cut along them by measured work
(:mod:`~pysph_iad.parallel.decompose`). Plain numpy: imports no MPI, so a run without ``mpirun``
never needs it. The layer sits beneath the time stepping, which will learn about ranks only
through it."""
