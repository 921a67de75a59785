"""Files in and out: ``mesh`` loads meshes into ``meshdata.MeshData`` (``ply`` with
``plyheader``, ``plyascii`` and ``plybinary``, ``obj`` and its MTL libraries ``mtl``,
``polygons`` to triangulate, trimesh for STL and OFF, ``text`` for rows of numbers);
``image`` writes PNG and EXR images through OpenImageIO, in the encodings of
``color``."""
