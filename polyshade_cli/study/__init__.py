"""``polyshade study``: every method's speed against its accuracy on analytic scenes
(``sweep``), against exact images (``analytic``), measured in 8-bit levels (``metrics``) and
drawn by ``plots``."""
