"""polyshade: a command-line renderer of polygon meshes.

The package is laid out as the pipeline it implements; each stage imports only from the
stages before it::

    scene (model, schema, reader) -> io (load and write) -> pipeline (prepare -> camera ->
    clip -> raster) -> shading (registered methods) -> pipeline (composite; render
    composes) -> study, cli

``pipeline.render.render_scene`` renders a scene; ``cli`` is the command line. The shared
helpers sit at the top: ``errors``, ``conventions`` (array layouts, spaces, colour spaces),
``files`` and ``shapes``.
"""

__version__ = "0.1.0"
