"""A run's configuration: the namelist engine (:mod:`~pysph_iad.config.namelist`: typed keys with
their documentation, units and ranges), the core groups (:mod:`~pysph_iad.config.schema`), the
scenes' parameter-group registry (:mod:`~pysph_iad.config.groups`) and the shipped namelists
(:mod:`~pysph_iad.config.shipped`). Imports only the layers below (core, geometry)."""
