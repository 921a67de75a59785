"""``--shading auto``: per triangle, the cheapest method provably within a tolerance of
Phong's image (``kernel``), from rigorous error bounds (``bounds``)."""
