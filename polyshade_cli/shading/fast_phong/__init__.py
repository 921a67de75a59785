"""Fast Phong shading (Bishop & Weimer 1986): ``taylor`` (the mathematics), ``bound`` (the
rigorous per-triangle error bound), ``estimate`` (the sampled estimate) and ``kernel``."""
