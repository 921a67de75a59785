"""The rendering pipeline, stage by stage::

    prepare -> camera -> clip -> raster -> interpolate -> (shading) -> composite

``prepare`` brings meshes into world space with crease-split vertex normals (``topology``:
welding, edges, winding), ``camera`` projects, ``clip`` cuts at the near plane and the guard
band, ``raster`` resolves visibility into the ``Fragments`` the shading kernels read,
``interpolate`` carries vertex attributes over them, ``composite`` makes the images. No
module here imports ``shading``: ``library.compose`` runs the stages and the methods for a
whole scene.
"""
