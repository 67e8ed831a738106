# the only files f2py scans: their public names are the Python-visible interface (pysph_iad._core)
api_source = files('api.f90')
gravity_api_source = files('api_gravity.f90')
render_api_source = files('api_render.f90')
