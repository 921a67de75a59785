"""polyshade: a renderer of polygon meshes, for the command line and for Python.

From Python (docs/python.md)::

    import polyshade_cli as ps

    img = ps.render("bunny.ply", shading="gouraud", resolution=(512, 512))
    img.color        # (H, W, 4) float32 linear RGBA, row 0 at the top
    img.save("bunny.png")

The public names (``__all__``) come from ``library`` and resolve on first use (PEP 562), so
that ``import polyshade_cli`` imports nothing heavy: the command line installs its signal
handlers before NumPy is imported.

The package is laid out as the pipeline it implements; each stage imports only from the
stages before it::

    scene (model, schema, reader) -> io (load and write) -> pipeline (prepare -> camera ->
    clip -> raster -> interpolate -> composite) -> shading (registered methods) -> library
    (compose: the stages run for a scene; render, Renderer, Image) -> study, cli

The shared helpers sit at the top: ``errors``, ``conventions`` (array layouts, spaces,
colour spaces), ``limits`` (the numeric limits of every input), ``files`` and ``shapes``.
"""

__version__ = "0.1.0"

__all__ = ["KEYWORDS", "METHODS", "Image", "ImageWriter", "InputError", "Light", "Material",
           "MeshData", "Renderer", "Scene", "SceneObject", "View", "mesh_data", "render"]


def __getattr__(name: str) -> object:
    """The public names of ``library``, imported on first use."""
    if name in __all__:
        from polyshade_cli import library

        return getattr(library, name)
    raise AttributeError(f"module 'polyshade_cli' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
