"""The rendering pipeline, stage by stage::

    prepare -> camera -> clip -> raster -> (shading) -> composite

``prepare`` brings meshes into world space with crease-split vertex normals, ``camera``
projects, ``clip`` cuts at the near plane and the guard band, ``raster`` resolves visibility
into the ``Fragments`` the shading kernels read, ``composite`` makes the images; ``render``
composes them for a whole scene.
"""
