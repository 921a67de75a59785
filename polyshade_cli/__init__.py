"""polyshade: a command-line renderer of polygon meshes.

The package is laid out as the pipeline it implements::

    load -> prepare -> camera -> clip -> raster -> shade -> resolve -> write

``render.render_scene`` composes the stages; ``cli`` is the command line.
"""

__version__ = "0.1.0"
