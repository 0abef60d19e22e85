"""CAD geometry: STEP files (step.py), the OpenCASCADE helpers (occ.py), a model folder's
``cad:`` section read into frames, meshes and exact mass (source.py), and the content-keyed
shape cache (shape_cache.py)."""
